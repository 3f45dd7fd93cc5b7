"""Headless rendering: choosing the GL backend, drawing the robots of several runs into
one MuJoCo scene, and projecting world points to pixels.

MuJoCo reads MUJOCO_GL when it is first imported, so `select_backend` runs first: the
user's MUJOCO_GL wins; otherwise egl, then osmesa, each probed in a child process."""

from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
from cddr_mj.core.lazy import mujoco
from cddr_mj.core.lazy import gl_context
from cddr_mj.core.errors import ConfigError

# MuJoCo's MUJOCO_GL values by platform, in the order tried
PLATFORM_GL = {"linux": ("egl", "osmesa"), "darwin": ("cgl", "glfw"), "win32": ("glfw",)}
CANDIDATES = next((v for k, v in PLATFORM_GL.items() if sys.platform.startswith(k)), ("egl", "osmesa"))
DEFAULTED = "CDDR_MJ_GL_DEFAULT"  # set when cddr_mj chose MUJOCO_GL at import (not the user)
_HINTS = {
    "linux": "install Mesa's EGL or OSMesa library (Debian: libegl1 libegl-mesa0 libgl1-mesa-dri libopengl0, or "
             "libosmesa6; Fedora: mesa-libEGL or mesa-libOSMesa), or pass --no-video",
    "darwin": "MuJoCo renders with CGL on macOS (MUJOCO_GL=cgl, or glfw with a display); check the mujoco install, "
              "or pass --no-video",
    "win32": "MuJoCo renders with GLFW on Windows (MUJOCO_GL=glfw): update the graphics driver, or pass --no-video",
}
DEBIAN_HINT = next((v for k, v in _HINTS.items() if sys.platform.startswith(k)), _HINTS["linux"])


# what MuJoCo's import accepts in MUJOCO_GL besides these platforms' own (its gl_context.py)
_MUJOCO_GL_ANY = ("", "glfw", "enable", "enabled", "on", "true", "1", "disable", "disabled", "off", "false", "0")
_MUJOCO_GL_OWN = {"linux": ("egl", "osmesa", "glx"), "darwin": ("cgl",), "win32": ("wgl",)}


def check_mujoco_gl() -> None:
    """Refuse, in one line, a MUJOCO_GL that MuJoCo's import would reject (before any
    command imports MuJoCo)."""
    v = os.environ.get("MUJOCO_GL")
    if v is None:
        return
    own = next((o for k, o in _MUJOCO_GL_OWN.items() if sys.platform.startswith(k)), ())
    if v.lower().strip() not in _MUJOCO_GL_ANY + own:
        raise ConfigError(f"MUJOCO_GL={v} is not a value MuJoCo takes here ({', '.join(own + ('glfw', 'disable'))}); "
                          "unset it and cddr_mj chooses a backend")


def default_backend() -> None:
    """At `import cddr_mj`: if the user chose no MUJOCO_GL and MuJoCo is not imported yet,
    take this platform's first candidate (no probe: cheap), marked as ours so that
    `select_backend` may still try the others. The Python API then renders without any
    set-up of its own (MuJoCo reads MUJOCO_GL once, at its import)."""
    if "MUJOCO_GL" not in os.environ and "mujoco" not in sys.modules:
        os.environ["MUJOCO_GL"] = CANDIDATES[0]
        os.environ[DEFAULTED] = CANDIDATES[0]

_PROBE = (
    "import mujoco\n"
    "m = mujoco.MjModel.from_xml_string('<mujoco><worldbody><geom size=\"0.1\"/></worldbody></mujoco>')\n"
    "r = mujoco.Renderer(m, 16, 16)\n"
    "r.update_scene(mujoco.MjData(m))\n"
    "assert r.render().shape == (16, 16, 3)\n"
    "r.close()\n"
)

REFERENCE_RGBA = (0.55, 0.0, 0.55, 1.0)
GHOST_ALPHA = 0.35


_GL_USED = False
_NO_GL: str | None = None  # why this process renders without GL (the 2-D path draws everything)


def set_no_gl(reason: str | None) -> None:
    """Render without GL in this process and the workers it forks (None: with GL again)."""
    global _NO_GL
    _NO_GL = reason


def no_gl() -> str | None:
    """Why there is no GL here, or None when MuJoCo renders."""
    return _NO_GL


def mujoco_gl_error() -> str | None:
    """Why MuJoCo could not load its GL library at import (it then keeps a placeholder
    context), or None; cheap: no context is made."""

    err = getattr(gl_context, "_import_error", None)
    return None if err is None else str(err).splitlines()[0]


def mark_gl_used() -> None:
    """Called before this process makes a GL context (a forked child of it can no longer make one)."""
    global _GL_USED
    _GL_USED = True


def gl_in_process() -> bool:
    """Whether this process has made a GL context: ours (marked), or anyone's on Mesa's CPU
    renderer (its llvmpipe threads). A process forked after that hangs in its first GL call,
    so such a process renders itself instead of forking renderers."""
    if _GL_USED:
        return True
    try:
        for t in os.listdir("/proc/self/task"):
            with open(f"/proc/self/task/{t}/comm") as f:
                if f.read().startswith("llvmpipe"):
                    return True
    except OSError:
        pass
    return False


class GLUnavailable(RuntimeError):
    """No OpenGL backend works on this machine."""


def _start_probe(backend: str):
    env = dict(os.environ, MUJOCO_GL=backend) if backend else {k: v for k, v in os.environ.items() if k != "MUJOCO_GL"}
    if backend == "osmesa":
        env.setdefault("PYOPENGL_PLATFORM", "osmesa")
    try:
        return subprocess.Popen([sys.executable, "-c", _PROBE], env=env, stdout=subprocess.PIPE,
                                stderr=subprocess.PIPE, text=True)
    except OSError as exc:
        return str(exc)


def _finish_probe(proc) -> str | None:
    """None if the probe rendered, else its last line of error."""
    if isinstance(proc, str):
        return proc
    try:
        out, err = proc.communicate(timeout=60)
    except subprocess.TimeoutExpired as exc:
        proc.kill()
        proc.communicate()
        return str(exc)
    if proc.returncode == 0:
        return None
    lines = [ln for ln in (err or out).strip().splitlines() if ln.strip()]
    return lines[-1] if lines else f"exit code {proc.returncode}"


def _probe(backend: str, meanwhile=None) -> str | None:
    proc = _start_probe(backend)
    if meanwhile is not None:
        try:
            meanwhile()
        except BaseException:
            if not isinstance(proc, str):
                proc.kill()
                proc.communicate()
            raise
    return _finish_probe(proc)


_HERE: list = []  # the one probe of this process's GL, once made: [None or why it failed]


def _probe_here() -> str | None:
    """Whether MuJoCo, imported already, renders with this process's MUJOCO_GL: probed once,
    in a child process with the same environment (a renderer made here after a failed one
    aborts the process in MuJoCo's C++), the answer kept for the process."""
    if not _HERE:
        err = mujoco_gl_error()  # MuJoCo could not even load the library: no probe needed
        _HERE.append(err if err is not None else _finish_probe(_start_probe(os.environ.get("MUJOCO_GL", ""))))
    return _HERE[0]


def select_backend(meanwhile=None) -> str:
    """Pick and export a working MUJOCO_GL; raise GLUnavailable with a one-line fix.
    `meanwhile` (work that does not import MuJoCo) runs while the first probe does."""
    user = os.environ.get("MUJOCO_GL")
    if user and os.environ.get(DEFAULTED) == user and "mujoco" not in sys.modules:
        user = None  # our own default, not the user's: every candidate may be tried
    if "mujoco" in sys.modules:  # too late to choose: check what this process has
        err = _probe_here()
        if err:
            raise GLUnavailable(f"rendering with MUJOCO_GL={user} failed ({err}); {DEBIAN_HINT}")
        return user or ""
    if user:
        err = _probe(user, meanwhile)
        if err:
            raise GLUnavailable(f"MUJOCO_GL={user} does not render here ({err}); {DEBIAN_HINT}")
        return user
    errors = []
    for backend in CANDIDATES:
        err = _probe(backend, meanwhile)
        meanwhile = None
        if err is None:
            os.environ["MUJOCO_GL"] = backend
            os.environ.pop(DEFAULTED, None)
            if backend == "osmesa":
                os.environ.setdefault("PYOPENGL_PLATFORM", "osmesa")
            return backend
        errors.append(f"{backend}: {err}")
    raise GLUnavailable(f"no OpenGL backend works ({'; '.join(errors)}); {DEBIAN_HINT}")


def scene_option():
    """Show the frame and anchors; hide the model's own effector and cables (the runs
    are drawn as extra geoms)."""

    opt = mujoco.MjvOption()
    opt.geomgroup[1] = 0
    opt.flags[mujoco.mjtVisFlag.mjVIS_TENDON] = False
    return opt


class SceneDrawer:
    """Appends geoms to an MjvScene after `update_scene`."""

    def __init__(self, scene):

        self._mj = mujoco
        self.scene = scene
        self._eye = np.eye(3).ravel()

    def _next(self):
        s = self.scene
        if s.ngeom >= s.maxgeom:
            return None
        g = s.geoms[s.ngeom]
        s.ngeom += 1
        return g

    def sphere(self, pos, radius, rgba):
        g = self._next()
        if g is not None:
            self._mj.mjv_initGeom(g, self._mj.mjtGeom.mjGEOM_SPHERE, np.array([radius, 0, 0]),
                                  np.asarray(pos, dtype=float), self._eye, np.asarray(rgba, dtype=np.float32))

    def box(self, pos, half, mat, rgba):
        """A box of half sizes `half` (m) at pos, oriented by the rotation matrix mat."""
        g = self._next()
        if g is not None:
            self._mj.mjv_initGeom(g, self._mj.mjtGeom.mjGEOM_BOX, np.asarray(half, dtype=float),
                                  np.asarray(pos, dtype=float), np.asarray(mat, dtype=float).ravel(),
                                  np.asarray(rgba, dtype=np.float32))

    def segment(self, a, b, width, rgba, line: bool = False):
        """A capsule of radius `width` (m) from a to b, or a GL line `width` pixels wide."""
        g = self._next()
        if g is None:
            return
        kind = self._mj.mjtGeom.mjGEOM_LINE if line else self._mj.mjtGeom.mjGEOM_CAPSULE
        self._mj.mjv_initGeom(g, kind, np.zeros(3), np.zeros(3), self._eye, np.asarray(rgba, dtype=np.float32))
        self._mj.mjv_connector(g, kind, width, np.asarray(a, dtype=float), np.asarray(b, dtype=float))

    def polyline(self, pts, width, rgba, line: bool = True):
        for a, b in zip(pts[:-1], pts[1:]):
            self.segment(a, b, width, rgba, line=line)


def to3(p, z: float = 0.0) -> np.ndarray:
    p = np.asarray(p, dtype=float)
    return np.concatenate([p, np.full(p.shape[:-1] + (1,), z)], axis=-1)


def world_to_pixel(model, data, camera: str, width: int, height: int, point) -> tuple[float, float]:
    """Pixel (column, row) of a world point seen by a fixed perspective camera."""
    cid = model.camera(camera).id
    pos = data.cam_xpos[cid]
    rot = data.cam_xmat[cid].reshape(3, 3)  # columns: camera x, y, z (looking along -z)
    v = rot.T @ (np.asarray(point, dtype=float) - pos)
    f = 0.5 * height / np.tan(np.deg2rad(model.cam_fovy[cid]) / 2)
    return (width / 2 + f * v[0] / -v[2], height / 2 - f * v[1] / -v[2])
