"""Any cable robot: the robot file (TOML), the library in models/robots/, and the maths of
any motion and any number of cables. Pure numpy, vectorised over leading pose dimensions.

A pose has the motion's coordinates: planar_point (x, y), planar_rigid (x, y, theta),
spatial_point (x, y, z), spatial_rigid (x, y, z, rx, ry, rz) with (rx, ry, rz) a rotation
vector, rad. Velocities are twists in the same coordinates, except that a spatial rigid
body's angular part is its angular velocity ω in the world frame (for planar bodies
theta_dot is ω_z). Cable i runs from anchor a_i (world frame) to attachment b_i (platform
frame): L_i = |a_i − p − R b_i|. With u_i the unit vector from the attachment toward the
anchor, the cables exert W t on the platform, W (m × n) with columns (u_i, (R b_i) × u_i)
restricted to the motion's coordinates, and L̇ = J ẋ with J = −Wᵀ.
"""

from __future__ import annotations

import hashlib
import math
from dataclasses import dataclass, field, replace as dc_replace
import contextlib
from functools import cached_property, lru_cache
from pathlib import Path
from typing import NamedTuple

import numpy as np

from cddr_mj.model import kinematics as kin

from cddr_mj.model import formats, pulleys, tension
from cddr_mj.model.rotations import _rotvec_to_matrix_one  # the one-pose Rodrigues of the hot paths
from cddr_mj.model.rotations import (matrix_to_rotvec, quat_to_rotvec, rot_z, rotvec_omega, rotvec_rate,  # noqa: F401
                                     rotvec_to_matrix, rotvec_to_quat, skew)  # (the robot maths' rotations, read from here too)
from cddr_mj.core.documents import read_document
from cddr_mj.core.errors import ConfigError, check_number
from cddr_mj.core.lazy import lapack

MOTIONS: dict[str, tuple[str, ...]] = {
    "planar_point": ("x", "y"),
    "planar_rigid": ("x", "y", "theta"),
    "spatial_point": ("x", "y", "z"),
    "spatial_rigid": ("x", "y", "z", "rx", "ry", "rz"),
}


@lru_cache(maxsize=1)
def _dposv():
    """LAPACK's Cholesky solve (a tenth of numpy.linalg.solve's overhead on a 6 × 6),
    looked up once."""
    return lapack.dposv


# rows of the full 6-D wrench (fx, fy, fz, mx, my, mz) each motion keeps
WRENCH_ROWS = {"planar_point": (0, 1), "planar_rigid": (0, 1, 5), "spatial_point": (0, 1, 2),
         "spatial_rigid": (0, 1, 2, 3, 4, 5)}
# W's rows of a rigid platform (WRENCH_ROWS): u_i's components `lin` and the moment components
# (R b_i) × u_i = r[a] u[b] − r[b] u[a] (component c: a = c+1, b = c+2, mod 3), as index arrays
_MOMENT_TERMS = {k: (np.array([r for r in v if r < 3]), np.array([(r - 2) % 3 for r in v if r >= 3], dtype=int),
                     np.array([(r - 1) % 3 for r in v if r >= 3], dtype=int)) for k, v in WRENCH_ROWS.items()}
DEFAULT_ROBOT = "cddr4"
ROBOT_KEYS = {"name", "source", "motion", "mass", "inertia", "gravity", "t_min", "t_max", "kv", "home", "bounds", "cable",
              "cables", "scenarios", "winch", "com", "unmapped"}
# a robot file's [cable] table: cables with mass, the same for every cable
# kg/m, N, damping ratio of the first modes, count; sag = false: cited data that runs keep massless unless
# --cable-density is given (robots list shows them and their sag at home)
CABLE_KEYS = ("density", "ea", "damping", "segments", "sag")
CABLE_DAMPING = 0.02  # the damping ratio of a cable's first axial and transverse modes, by default
CABLE_SEGMENTS = 20  # the segments of a cable with mass, by default
# a robot file's [winch] table: one drive, applied to every cable (motor-side values)
WINCH_KEYS = ("inertia", "gear", "radius", "viscous", "coulomb")  # kg m², motor turns per drum turn, m, N m s/rad, N m


@lru_cache(maxsize=1)
def models_dir() -> Path:
    """The MJCF files and the robot library: inside the installed package (the wheel ships
    the repository's top-level models/ as cddr_mj/models/, see pyproject.toml), or the
    checkout's models/ (found once: every robot's config asks for it)."""
    package = Path(__file__).resolve().parents[1]
    for d in (package / "models", package.parent / "models"):
        if (d / "scene.xml").is_file() and (d / "robots").is_dir():
            return d
    raise FileNotFoundError(f"models/ (scene.xml, robots/) is neither in {package} nor in {package.parent}; "
                            "reinstall cddr_mj")


def robots_dir() -> Path:
    """The robot library (models/robots/*.toml)."""
    return models_dir() / "robots"


FIELD_DIR = "field"  # models/robots/field/: the field's robots, converted from CASPR and WireX as published


def library() -> tuple[str, ...]:
    """The names of the project's own robots (models/robots/*.toml)."""
    return tuple(sorted(p.stem for p in robots_dir().glob("*.toml")))


def field_library() -> tuple[str, ...]:
    """The names of the field's robots (models/robots/field/*.toml): every single-body model of
    CASPR's and WireX's repositories that converts, as published (each names its source)."""
    return tuple(sorted(p.stem for p in (robots_dir() / FIELD_DIR).glob("*.toml")))


def library_file(name: str) -> Path | None:
    """The file of a library robot (the project's own, then the field's), or None."""
    for p in (robots_dir() / f"{name}.toml", robots_dir() / FIELD_DIR / f"{name}.toml"):
        if p.is_file():
            return p
    return None


def _vec(name: str, v, size: int | tuple[int, ...]) -> tuple[float, ...]:
    sizes = (size,) if isinstance(size, int) else size
    if not isinstance(v, (list, tuple)) or len(v) not in sizes:
        raise ConfigError(f"{name} must be a list of {' or '.join(map(str, sizes))} number{'s' if sizes != (1,) else ''}, "
                          f"got {v!r}")
    for x in v:
        check_number(name, x)
    return tuple(float(x) for x in v)


class Drive(NamedTuple):
    """One winch drive as the cable sees it: reflected inertia A (kg), viscous damping D
    (N s/m) and dry friction F (N), from the motor-side values of a robot file's [winch]
    table: A = J (G/r)², D = b (G/r)², F = c G/r."""

    armature: float = 0.0  # kg
    damping: float = 0.0  # N s/m
    friction: float = 0.0  # N

    @classmethod
    def of_winch(cls, inertia: float, gear: float, radius: float, viscous: float = 0.0, coulomb: float = 0.0) -> "Drive":
        k = gear / radius  # motor rad per cable metre
        return cls(armature=inertia * k * k, damping=viscous * k * k, friction=coulomb * k)


@dataclass(frozen=True)
class Robot:
    """A cable robot as its file describes it (SI units)."""

    name: str
    motion: str
    mass: float
    anchors: tuple  # (n, 3) world frame
    attachments: tuple  # (n, 3) platform frame
    inertia: tuple = ()  # planar_rigid (Izz,), spatial_rigid (Ixx, Iyy, Izz[, Ixy, Ixz, Iyz]), about the centre of mass
    gravity: tuple = (0.0, 0.0, 0.0)
    t_min: float = 0.5
    t_max: float = 50.0
    kv: float | None = None  # the winch servo gain the file suggests, N/(m/s)
    home: tuple = ()  # the default start pose
    bounds: tuple = ()  # ((lo...), (hi...)) of the position coordinates: leaving it ends a run
    scenarios: dict = field(default_factory=dict, compare=False, hash=False)  # {reference: {param: value}}
    bounds_given: bool = False  # the file states its bounds (else: the anchors' box, see default_bounds)
    source: str = ""
    path: str = ""
    winch: tuple = ()  # the [winch] table: (inertia, gear, radius, viscous, coulomb), or () for none
    cable: tuple = ()  # the [cable] table: (density, ea, damping, segments, sag), or () for massless cables
    cable_per: tuple = ()  # per cable (density, ea) where a [[cables]] entry overrides the table; () where none does
    com: tuple = (0.0, 0.0, 0.0)  # the centre of mass in the platform frame, m (rigid platforms)
    # caster pulleys (model.pulleys): per cable (radius, ux, uy, uz), radius 0 for none; () for none at all
    pulleys: tuple = ()

    def __post_init__(self):
        if self.motion not in MOTIONS:
            raise ConfigError(f"robot {self.name}: motion must be one of {', '.join(MOTIONS)}, got {self.motion!r}")
        n, m = len(self.anchors), self.m
        if n < m + 1 and not (n == m and any(self.gravity)):
            raise ConfigError(f"robot {self.name}: {self.motion} needs at least {m + 1} cables (n >= m + 1), or {m} "
                              f"under gravity (a crane, n = m), got {n}")

    # --- the robot's shape ---------------------------------------------------------------
    @property
    def coords(self) -> tuple[str, ...]:
        return MOTIONS[self.motion]

    @property
    def m(self) -> int:
        return len(self.coords)

    @property
    def n(self) -> int:
        return len(self.anchors)

    @property
    def planar(self) -> bool:
        return self.motion.startswith("planar")

    @property
    def rigid(self) -> bool:
        return self.motion.endswith("rigid")

    @property
    def npos(self) -> int:
        """How many of the coordinates are positions (the rest are angles)."""
        return 2 if self.planar else 3

    @cached_property
    def A(self) -> np.ndarray:
        return np.asarray(self.anchors, dtype=float)

    @cached_property
    def B(self) -> np.ndarray:
        return np.asarray(self.attachments, dtype=float)

    @cached_property
    def A2(self) -> np.ndarray:
        """(n, 2) anchors of a planar robot."""
        return np.asarray(self.anchors, dtype=float)[:, :2]

    @property
    def _point2(self) -> bool:  # planar point masses use kinematics.py, the paper's own equations
        return self.motion == "planar_point" and not self.pulleys

    @cached_property
    def _pulley_arrays(self) -> tuple[np.ndarray, np.ndarray]:
        """The pulleys' radii (n,) and unit axes (n, 3) (radius 0: a fixed point)."""
        P = np.asarray(self.pulleys, dtype=float).reshape(self.n, 4)
        return P[:, 0], P[:, 1:] / np.linalg.norm(P[:, 1:], axis=-1, keepdims=True)

    def pulley_wrap(self, pose) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """With caster pulleys: the points (..., n, 3) where the cables leave their wheels,
        the lengths wrapped on them (..., n) and the wheels' centres (model.pulleys.wrap)."""
        r, u = self._pulley_arrays
        return pulleys.wrap(self.A, u, r, self.attachment_points(pose))

    def exits(self, pose) -> np.ndarray:
        """Where each cable leaves the frame toward the platform, (..., n, 3): its anchor, or
        over a caster pulley the point it leaves the wheel."""
        if not self.pulleys:
            return np.broadcast_to(self.A, np.shape(self.attachment_points(pose)))
        return self.pulley_wrap(pose)[0]

    def cable_paths(self, pose, k: int = 9) -> list:
        """Each cable's path in the world at one pose, fixed point to attachment: the straight
        chord, or over a caster pulley k points along its arc on the wheel and then the free
        run (what the painter and `robots show` draw)."""
        B = self.attachment_points(np.asarray(pose, dtype=float))
        if not self.pulleys:
            return [np.array([a, b]) for a, b in zip(self.A, B)]
        _, wrapped, C = self.pulley_wrap(np.asarray(pose, dtype=float))
        out = []
        for i, (a, b) in enumerate(zip(self.A, B)):
            r, u = self.pulleys[i][0], np.asarray(self.pulleys[i][1:], dtype=float)
            if r <= 0:
                out.append(np.array([a, b]))
                continue
            e = (C[i] - a) / r
            th = np.pi - np.linspace(0.0, wrapped[i] / r, k)
            out.append(np.vstack([C[i] + r * (np.cos(th)[:, None] * e + np.sin(th)[:, None] * u), b]))
        return out

    @property
    def inertia_matrix(self) -> np.ndarray:
        """The inertia tensor (3, 3) about the centre of mass in the platform frame (planar:
        Izz alone)."""
        return inertia_tensor(self.inertia)

    @property
    def drive(self) -> "Drive":
        """The [winch] table seen at the cable (Drive.of_winch); no drive without a table."""
        return Drive.of_winch(*self.winch) if self.winch else Drive()

    @property
    def effective_mass(self) -> float:
        """The smallest inertia a cable pulls against, kg: 1/(1/m + r²/I_min) with r the
        largest attachment radius (m itself for point masses)."""
        if not self.rigid:
            return self.mass
        r2 = float(((self.B - np.asarray(self.com)) ** 2).sum(axis=1).max())
        i_min = self.inertia[0] if len(self.inertia) == 1 else float(np.linalg.eigvalsh(self.inertia_matrix).min())
        return 1.0 / (1.0 / self.mass + r2 / i_min)

    def gravity_wrench(self, pose=None) -> np.ndarray:
        """w (m,), or (..., m) at poses: what the cables must exert to hold the platform
        against gravity, its moment about the platform frame's origin where the centre of
        mass lies elsewhere (R c × −m g: then it depends on the pose, which must be given)."""
        f = -self.mass * np.asarray(self.gravity, dtype=float)
        if not any(self.com) or not self.rigid:
            full = np.zeros(6)
            full[:3] = f
            return full[list(WRENCH_ROWS[self.motion])] if pose is None else np.broadcast_to(
                full[list(WRENCH_ROWS[self.motion])], np.shape(pose)[:-1] + (self.m,)).copy()
        if pose is None:
            raise ValueError(f"robot {self.name}: its centre of mass is off the platform frame's origin; "
                             "gravity_wrench needs the pose")
        rc = np.einsum("...ij,j->...i", self.rotation(pose), np.asarray(self.com, dtype=float))
        full = np.zeros(np.shape(pose)[:-1] + (6,))
        full[..., :3] = f
        full[..., 3:] = np.cross(rc, f)
        return full[..., list(WRENCH_ROWS[self.motion])]

    # --- kinematics ----------------------------------------------------------------------
    def _split(self, pose):
        pose = np.asarray(pose, dtype=float)
        if pose.shape[-1] != self.m:
            raise ValueError(f"a {self.motion} pose has {self.m} coordinates {self.coords}, got shape {pose.shape}")
        pos = np.zeros(pose.shape[:-1] + (3,))
        pos[..., : self.npos] = pose[..., : self.npos]
        return pose, pos

    def rotation(self, pose) -> np.ndarray:
        """R (..., 3, 3) of the platform."""
        pose = np.asarray(pose, dtype=float)
        if self.motion == "planar_rigid":
            return rot_z(pose[..., 2])
        if self.motion == "spatial_rigid":
            return rotvec_to_matrix(pose[..., 3:6])
        return np.broadcast_to(np.eye(3), pose.shape[:-1] + (3, 3))

    def rotated_attachments(self, pose) -> np.ndarray:
        """R b_i (..., n, 3): the attachments turned with the platform, from its origin."""
        return self.B @ np.swapaxes(self.rotation(pose), -1, -2)

    def attachment_points(self, pose) -> np.ndarray:
        """b_i in the world frame, (..., n, 3)."""
        pose, pos = self._split(pose)
        return pos[..., None, :] + self.rotated_attachments(pose)

    def cable_vectors(self, pose) -> np.ndarray:
        """From each attachment to its anchor (over a pulley: to where it leaves the wheel),
        world frame, (..., n, 3)."""
        if self.pulleys:
            return self.pulley_wrap(pose)[0] - self.attachment_points(pose)
        return self.A - self.attachment_points(pose)

    def lengths(self, pose) -> np.ndarray:
        """Inverse kinematics: L (..., n) (over a pulley: from its fixed point, the wrap r β
        plus the free length)."""
        if self._point2:
            return kin.cable_lengths(pose, self.A2)
        if self.pulleys:
            T, wrapped, _ = self.pulley_wrap(pose)
            return wrapped + kin.norms(T - self.attachment_points(pose))
        return kin.norms(self.cable_vectors(pose))

    def structure_matrix(self, pose) -> np.ndarray:
        """W (..., m, n): the wrench the cables exert is W t."""
        if self._point2:
            return tension.structure_matrix(self.A2, pose)
        exits = self.exits(pose) if self.pulleys else self.A  # over a pulley: the free segment's direction
        pose, pos = self._split(pose)
        if self.motion == "spatial_point":  # no attachment offsets: W's columns are the unit vectors
            d = exits - pos[..., None, :]
            return np.swapaxes(d / kin.norms(d, keepdims=True), -1, -2)
        rb = self.rotated_attachments(pose)  # R b_i, once for both uses
        d = exits - (pos[..., None, :] + rb)
        u = d / kin.norms(d, keepdims=True)
        lin, a, b = _MOMENT_TERMS[self.motion]  # the moment's rows the motion keeps: (R b_i) × u_i's a-b products
        moment = rb[..., a] * u[..., b] - rb[..., b] * u[..., a]
        return np.swapaxes(np.concatenate([u[..., lin], moment], axis=-1), -1, -2)  # (..., m, n)

    @cached_property
    def _AT(self) -> np.ndarray:
        return np.ascontiguousarray(self.A.T)

    @cached_property
    def _BT(self) -> np.ndarray:
        return np.ascontiguousarray(self.B.T)

    def _wrench_one(self, pose) -> np.ndarray:
        """W (6, n) of a rigid spatial platform without pulleys at one pose, in the fewest
        numpy calls: rows u_i and (R b_i) × u_i. Equal to structure_matrix to rounding, not
        bitwise: the kinematic plant's right-hand side alone uses it (it has no batched twin,
        where a controller's law must give a batch of runs each run's own numbers)."""
        p = np.asarray(pose, dtype=float).tolist()
        rb = _rotvec_to_matrix_one(p[3], p[4], p[5]) @ self._BT  # (3, n): R b_i
        d = self._AT - rb
        d[0] -= p[0]
        d[1] -= p[1]
        d[2] -= p[2]
        w = np.empty((6, self.n))
        np.divide(d, np.sqrt((d * d).sum(axis=0)), out=w[:3])
        (r0, r1, r2), (u0, u1, u2) = rb, w[:3]
        np.multiply(r1, u2, out=w[3])
        w[3] -= r2 * u1
        np.multiply(r2, u0, out=w[4])
        w[4] -= r0 * u2
        np.multiply(r0, u1, out=w[5])
        w[5] -= r1 * u0
        return w

    def jacobian(self, pose) -> np.ndarray:
        """J (..., n, m) with L̇ = J ẋ (ẋ the twist): J = −Wᵀ."""
        if self._point2:
            return kin.jacobian(pose, self.A2)
        return -np.swapaxes(self.structure_matrix(pose), -1, -2)

    def cable_rates(self, pose, twist) -> np.ndarray:
        """L̇ = J ẋ, (..., n)."""
        if self._point2:
            return kin.cable_rates(pose, twist, self.A2)
        return np.einsum("...ij,...j->...i", self.jacobian(pose), np.asarray(twist, dtype=float))

    def twist_of_rates(self, pose, ldot) -> np.ndarray:
        """The least-squares twist J⁺ L̇, (..., m)."""
        if self._point2:
            pinv, ldot = kin.pseudo_inverse(kin.jacobian(pose, self.A2)), np.asarray(ldot, dtype=float)
            return pinv @ ldot if ldot.ndim == 1 else (pinv @ ldot[..., None])[..., 0]
        j = self.jacobian(pose)
        jt = np.swapaxes(j, -1, -2)
        return np.einsum("...ij,...j->...i", np.linalg.solve(jt @ j, jt), np.asarray(ldot, dtype=float))

    def pose_rate_of_rates(self, pose, ldot) -> np.ndarray:
        """d(pose)/dt of the least-squares twist J⁺ L̇ at one pose, (m,): pose_rate(pose,
        twist_of_rates(pose, ldot)); a rigid spatial platform without pulleys in lean code
        (Rodrigues and J_l⁻¹ in scalars, one 6 × 6 solve: the kinematic plant's right-hand
        side, about ten times fewer numpy calls), equal to the general path to rounding."""
        if self.motion != "spatial_rigid" or self.pulleys:
            return self.pose_rate(pose, self.twist_of_rates(pose, ldot))
        w = self._wrench_one(pose)  # J = −Wᵀ: the twist solves W Wᵀ v = −W L̇ (Cholesky)
        x, info = _dposv()(w @ w.T, w @ np.asarray(ldot, dtype=float))[1:]
        if info:  # not positive definite: the cables do not span the twists here
            x = np.linalg.solve(w @ w.T, w @ np.asarray(ldot, dtype=float))
        vx, vy, vz, wx, wy, wz = (-x).tolist()
        rx, ry, rz = np.asarray(pose, dtype=float)[3:6].tolist()
        t2 = rx * rx + ry * ry + rz * rz
        th = math.sqrt(t2)
        c = 1.0 / 12 if th < 1e-6 else 1 / t2 - (1 + math.cos(th)) / (2 * th * math.sin(th))
        cx, cy, cz = ry * wz - rz * wy, rz * wx - rx * wz, rx * wy - ry * wx  # r × ω
        ccx, ccy, ccz = ry * cz - rz * cy, rz * cx - rx * cz, rx * cy - ry * cx  # r × (r × ω)
        return np.array([vx, vy, vz, wx - 0.5 * cx + c * ccx, wy - 0.5 * cy + c * ccy, wz - 0.5 * cz + c * ccz])

    def pose_rate(self, pose, twist) -> np.ndarray:
        """d(pose)/dt for a twist: the twist itself, except a rotation vector's rate
        ṙ = J_l(r)⁻¹ ω."""
        twist = np.asarray(twist, dtype=float)
        if self.motion != "spatial_rigid":
            return twist
        pose = np.asarray(pose, dtype=float)
        return np.concatenate([twist[..., :3], rotvec_rate(pose[..., 3:6], twist[..., 3:6])], axis=-1)

    def twist_of_pose_rate(self, pose, rate) -> np.ndarray:
        """The inverse of pose_rate: the twist of a pose's rate (a rotation vector's rate
        turned into the world-frame ω = J_l(r) ṙ). Applied to a pose's second derivative it
        gives ω̇ without the J̇_l ṙ term (second order in the rotation's rate)."""
        rate = np.array(rate, dtype=float)
        if self.motion == "spatial_rigid":
            rate[..., 3:6] = rotvec_omega(np.asarray(pose, dtype=float)[..., 3:6], rate[..., 3:6])
        return rate

    def pose_error(self, pd, p) -> np.ndarray:
        """e = pd ⊖ p: the difference, the angle wrapped to (−π, π] (planar rigid), the
        world-frame rotation vector of R_d Rᵀ (spatial rigid)."""
        return pose_error(self.motion, pd, p)

    def forward_kinematics(self, lengths, guess=None, iterations: int = 50) -> np.ndarray:
        """The pose whose cable lengths best match `lengths` (least squares, Gauss-Newton
        from `guess`, the home pose by default)."""
        lengths = np.asarray(lengths, dtype=float)
        x = np.array(self.home if guess is None else guess, dtype=float)
        x = np.broadcast_to(x, lengths.shape[:-1] + (self.m,)).copy()
        for _ in range(iterations):
            r = self.lengths(x) - lengths
            step = self.twist_of_rates(x, r)  # J dx = r to first order
            x = x - self.pose_rate(x, step)
            if np.max(np.abs(step)) < 1e-14:
                break
        return x

    def bounds_error(self, pose) -> str | None:
        """Why a pose is outside the robot's bounds, or None."""
        lo, hi = (np.asarray(b, dtype=float) for b in self.bounds)
        q = np.asarray(pose, dtype=float)[: self.npos]
        if not np.all(np.isfinite(q)):
            return f"pose {tuple(np.round(np.asarray(pose, dtype=float), 6).tolist())} is not finite"
        if np.all(q > lo) and np.all(q < hi):
            return None
        box = ", ".join(f"{c} in ({a:g}, {b:g})" for c, a, b in zip(self.coords, lo, hi))
        return f"pose {tuple(float(f'{v:.6g}') for v in pose)} is outside the workspace (the robot's bounds) {box} m"

    def describe(self) -> str:
        return (f"{self.name}: {self.motion} {self.coords}, {self.n} cables, {self.mass:g} kg"
                + (f", inertia {self.inertia}" if self.inertia else "")
                + (f", gravity {self.gravity}" if any(self.gravity) else ", no gravity")
                + f", tensions [{self.t_min:g}, {self.t_max:g}] N")


def pose_error(motion: str, pd, p) -> np.ndarray:
    """pd ⊖ p for a motion (see Robot.pose_error)."""
    pd, p = np.asarray(pd, dtype=float), np.asarray(p, dtype=float)
    e = pd - p
    if motion == "planar_rigid":
        e[..., 2] = (e[..., 2] + math.pi) % (2 * math.pi) - math.pi
    elif motion == "spatial_rigid":
        rd, r = rotvec_to_matrix(pd[..., 3:6]), rotvec_to_matrix(p[..., 3:6])
        e[..., 3:6] = matrix_to_rotvec(rd @ np.swapaxes(r, -1, -2))
    return e


# --- files ----------------------------------------------------------------------------------
def _table(where: str, name: str, t, keys: tuple, required: tuple, hint: str) -> dict:
    """A robot file's [name] table: a table of `keys` only, holding every `required` one
    (`hint` says what each is); one line naming what to change otherwise."""
    if not isinstance(t, dict):
        raise ConfigError(f"{where}: {name} is a table ({', '.join(keys)})")
    bad = sorted(set(t) - set(keys))
    if bad:
        raise ConfigError(f"{where}: {name} has no key {bad[0]!r}; it has {', '.join(keys)}")
    for k in required:
        if k not in t:
            raise ConfigError(f"{where}: {name} needs {k} ({hint})")
    return t


def _pulley(where: str, p, planar: bool) -> tuple:
    """A cable's `pulley = {radius = R, axis = [ux, uy, uz]}`: (R, unit axis), or
    (0, 0, 0, 1) for none."""
    if p is None:
        return (0.0, 0.0, 0.0, 1.0)
    if not isinstance(p, dict) or set(p) - {"radius", "axis"} or "radius" not in p:
        raise ConfigError(f"{where}: a table {{radius = R (m), axis = [ux, uy, uz]}} (the swivel axis, along which "
                          "the incoming cable runs into the wheel at the anchor)")
    if planar:
        raise ConfigError(f"{where}: caster pulleys are modelled on spatial robots (a planar robot's cables stay in "
                          "its plane)")
    check_number(f"{where} radius", p["radius"], positive=True)
    u = _vec(f"{where} axis", p.get("axis", [0.0, 0.0, 1.0]), 3)
    norm = float(np.linalg.norm(u))
    if not norm > 0:
        raise ConfigError(f"{where} axis: a nonzero vector, got {list(u)}")
    return (float(p["radius"]),) + tuple(float(x) / norm for x in u)


def _from_dict(d: dict, name: str, path: str = "") -> Robot:
    where = f"robot file {path or name}"  # every refusal names the file, the key and the cause
    if not isinstance(d, dict):
        raise ConfigError(f"{where}: expected a table of keys")
    unknown = sorted(set(d) - ROBOT_KEYS)
    if unknown:
        raise ConfigError(f"{where}: unknown key {unknown[0]!r}; keys are {', '.join(sorted(ROBOT_KEYS))}")
    motion = d.get("motion")
    if motion not in MOTIONS:
        raise ConfigError(f"{where}: motion must be one of {', '.join(MOTIONS)}, got {motion!r}")
    planar, rigid = motion.startswith("planar"), motion.endswith("rigid")
    mass = d.get("mass")
    check_number(f"{where}: mass", mass, positive=True)
    inertia = ()
    if rigid:
        inertia = _vec(f"{where}: inertia", d.get("inertia"), 1 if planar else (3, 6))
        for v in inertia[:3]:
            check_number(f"{where}: inertia", v, positive=True)
        if not planar:
            _check_triangle(where, inertia)
    elif "inertia" in d:
        raise ConfigError(f"{where}: inertia: a point mass has none; remove it or choose a rigid motion")
    com = (0.0, 0.0, 0.0)
    if "com" in d:
        if not rigid:
            raise ConfigError(f"{where}: com: a point mass is its centre of mass; remove it or choose a rigid motion")
        com = _vec(f"{where}: com", d["com"], (2, 3) if planar else 3)
        com = com + (0.0,) * (3 - len(com))
        if planar and com[2] != 0.0:
            raise ConfigError(f"{where}: com: a planar platform's centre of mass lies in the x-y plane (z = 0)")
    gravity = _vec(f"{where}: gravity", d.get("gravity", [0.0, 0.0, 0.0]), 3)
    if planar and gravity[2] != 0.0:
        raise ConfigError(f"{where}: gravity: a planar robot moves in the x-y plane; its gravity has no z")
    t_min, t_max = d.get("t_min", 0.5), d.get("t_max", 50.0)
    check_number(f"{where}: t_min", t_min, nonnegative=True)
    check_number(f"{where}: t_max", t_max, positive=True)
    if not t_min < t_max:
        raise ConfigError(f"{where}: t_min ({t_min:g} N) must be below t_max ({t_max:g} N)")
    kv = d.get("kv")
    if kv is not None:
        check_number(f"{where}: kv", kv, positive=True)
    cables = d.get("cables")
    if not isinstance(cables, list) or not cables or not all(isinstance(c, dict) for c in cables):
        raise ConfigError(f"{where}: cables: needs [[cables]] tables, each with an anchor")
    anchors, attach, pulley_rows = [], [], []
    dims = (2, 3) if planar else 3  # a planar robot's z may be left out (it is 0); a spatial one's may not
    own_cable = []  # per cable (density, ea) overriding the [cable] table's (None: the table's)
    for i, c in enumerate(cables, start=1):
        extra = sorted(set(c) - {"anchor", "attachment", "name", "pulley", "density", "ea"})
        if extra:
            raise ConfigError(f"{where}: cable {i} has unknown key {extra[0]!r} (anchor, attachment, pulley, density, "
                              "ea)")
        for k in ("density", "ea"):
            if k in c:
                check_number(f"{where}: cable {i} {k}", c[k], positive=True)
        own_cable.append((c.get("density"), c.get("ea")))
        pulley_rows.append(_pulley(f"{where}: cable {i} pulley", c.get("pulley"), planar))
        a = _vec(f"{where}: cable {i} anchor", c.get("anchor"), dims)
        b = _vec(f"{where}: cable {i} attachment", c.get("attachment", [0.0, 0.0, 0.0]), dims)
        a, b = a + (0.0,) * (3 - len(a)), b + (0.0,) * (3 - len(b))
        if planar and (a[2] != 0.0 or b[2] != 0.0):
            raise ConfigError(f"{where}: cable {i} leaves the x-y plane of a planar robot (z != 0)")
        if not rigid and any(b):
            raise ConfigError(f"{where}: cable {i} attachment: a point mass has no attachment offsets")
        anchors.append(a)
        attach.append(b)
    m = len(MOTIONS[motion])
    if len(anchors) < m + 1 and not (len(anchors) == m and any(gravity)):
        raise ConfigError(f"{where}: cables: {motion} needs at least {m + 1} cables (n >= m + 1), or {m} under "
                          f"gravity (a crane, n = m: its weight keeps them taut), got {len(anchors)}")
    A = np.asarray(anchors)
    npos = 2 if planar else 3
    home = d.get("home")
    if home is None:
        home = tuple(A.mean(axis=0)[:npos]) + (0.0,) * (m - npos)
    home = _vec(f"{where}: home", home, m)
    if "bounds" in d:
        b = d["bounds"]
        if not isinstance(b, list) or len(b) != 2:
            raise ConfigError(f"{where}: bounds is [[lo...], [hi...]] of the position coordinates")
        bounds = (_vec(f"{where}: bounds", b[0], npos), _vec(f"{where}: bounds", b[1], npos))
    else:
        bounds = default_bounds(A, npos)
    if not all(a < b for a, b in zip(*bounds)):
        raise ConfigError(f"{where}: bounds must have lo < hi in every coordinate")
    winch = ()
    if "winch" in d:
        wt = _table(where, "winch", d["winch"], WINCH_KEYS, ("inertia", "gear", "radius"),
                    "inertia kg m², gear, radius m; viscous and coulomb are optional")
        for k in ("inertia", "gear", "radius"):
            check_number(f"{where}: winch {k}", wt[k], positive=True)
        for k in ("viscous", "coulomb"):
            check_number(f"{where}: winch {k}", wt.get(k, 0.0), nonnegative=True)
        winch = tuple(float(wt.get(k, 0.0)) for k in WINCH_KEYS)
    cable = ()
    if "cable" in d:
        ct = _table(where, "cable", d["cable"], CABLE_KEYS, ("density", "ea"),
                    "density kg/m, ea N; damping, segments and sag are optional")
        check_number(f"{where}: cable density", ct["density"], nonnegative=True)
        check_number(f"{where}: cable ea", ct["ea"], positive=True)
        check_number(f"{where}: cable damping", ct.get("damping", CABLE_DAMPING), nonnegative=True)
        seg = ct.get("segments", CABLE_SEGMENTS)
        if isinstance(seg, bool) or not isinstance(seg, int) or seg < 2:
            raise ConfigError(f"{where}: cable segments must be a whole number >= 2, got {seg!r}")
        sag = ct.get("sag", True)
        if not isinstance(sag, bool):
            raise ConfigError(f"{where}: cable sag is true or false (false: the cables' data, kept massless in runs "
                              f"unless --cable-density is given), got {sag!r}")
        cable = (float(ct["density"]), float(ct["ea"]), float(ct.get("damping", CABLE_DAMPING)), int(seg), sag)
    cable_per = ()
    if any(v is not None for pair in own_cable for v in pair):  # a cable's own density or EA
        if not cable:
            raise ConfigError(f"{where}: a cable's density or ea overrides the [cable] table's: give the table "
                              "(density, ea) too")
        cable_per = tuple((float(cable[0] if d_ is None else d_), float(cable[1] if e_ is None else e_))
                          for d_, e_ in own_cable)
    unmapped = d.get("unmapped", [])
    if not isinstance(unmapped, list) or not all(isinstance(u, str) for u in unmapped):
        raise ConfigError(f"{where}: unmapped is a list of strings (what a converted file could not map)")
    scen = d.get("scenarios", {})
    if not isinstance(scen, dict) or not all(isinstance(v, dict) for v in scen.values()):
        raise ConfigError(f"{where}: [scenarios.NAME] tables hold a reference's parameters")
    rob = Robot(name=str(d.get("name", name)), motion=motion, mass=float(mass), anchors=tuple(anchors),
                attachments=tuple(attach), inertia=inertia, gravity=gravity, t_min=float(t_min), t_max=float(t_max),
                kv=None if kv is None else float(kv), home=home, bounds=bounds, scenarios=scen, bounds_given="bounds" in d,
                source=str(d.get("source", "")), path=path, winch=winch, com=com, cable=cable, cable_per=cable_per,
                pulleys=tuple(pulley_rows) if any(r[0] > 0 for r in pulley_rows) else ())
    if d.get("home") is None:
        rob = dc_replace(rob, home=default_home(rob))
    msg = rob.bounds_error(rob.home)
    if msg:
        raise ConfigError(f"{where}: home: {msg.replace('pose', 'the home pose', 1)}")
    check_geometry(rob, where)
    weight = rob.mass * float(np.linalg.norm(rob.gravity))
    if weight > rob.n * rob.t_max:
        raise ConfigError(f"{where}: mass: its weight {weight:.4g} N exceeds what all {rob.n} cables pull at t_max "
                          f"({rob.n} x {rob.t_max:g} N): check the units of mass (kg) and t_max (N)")
    return rob


def default_home(rob: Robot) -> tuple:
    """The home of a robot file that gives none: the anchors' centre, moved to the middle of
    the bounds in a coordinate where the anchors lie flat (a suspended robot's anchors all at
    one height: their centre is on the anchor plane, outside the workspace); where gravity
    acts and the statics fail there, the point along that coordinate nearest the middle
    whose weight the cables hold within [t_min, t_max]."""
    q = np.array(rob.home, dtype=float)
    lo, hi = (np.asarray(b, dtype=float) for b in rob.bounds)
    flat = [i for i in range(rob.npos) if not lo[i] < q[i] < hi[i]]
    if not flat:
        return tuple(map(float, q))
    for i in flat:
        q[i] = 0.5 * (lo[i] + hi[i])

    def held(pose) -> bool:
        W = rob.structure_matrix(pose)
        if np.linalg.matrix_rank(W) < rob.m:
            return False
        return bool(tension.held_within(tension.closed_form(W, rob.gravity_wrench(pose), rob.t_min, rob.t_max),
                                        rob.t_min, rob.t_max))

    if any(rob.gravity) and not held(q):
        i = flat[0]
        cands = sorted(np.linspace(lo[i], hi[i], 41)[1:-1], key=lambda v: abs(v - 0.5 * (lo[i] + hi[i])))
        for v in cands:
            p = q.copy()
            p[i] = v
            if held(p):
                q = p
                break
    return tuple(map(float, q))


def inertia_tensor(inertia) -> np.ndarray:
    """(3, 3) of a robot file's inertia: (Izz,) of a planar body, (Ixx, Iyy, Izz) or with
    (Ixy, Ixz, Iyz) of a spatial one; zeros for none."""
    if not inertia:
        return np.zeros((3, 3))
    if len(inertia) == 1:
        return np.diag([0.0, 0.0, inertia[0]])
    ixx, iyy, izz, ixy, ixz, iyz = (tuple(inertia) + (0.0, 0.0, 0.0))[:6]
    return np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]], dtype=float)


def _check_triangle(where: str, inertia) -> None:
    """A rigid body's inertia tensor: positive definite, its principal moments each at most
    the sum of the other two."""
    if len(inertia) == 6:
        ev = np.linalg.eigvalsh(inertia_tensor(inertia))
        if ev[0] <= 0:
            raise ConfigError(f"{where}: inertia {list(inertia)} is not positive definite (principal moments "
                              f"{', '.join(f'{v:.4g}' for v in ev)})")
        inertia = tuple(float(v) for v in ev)
    ixx, iyy, izz = inertia
    for a, b, c, k in ((ixx, iyy, izz, "Izz"), (iyy, izz, ixx, "Ixx"), (izz, ixx, iyy, "Iyy")):
        if c > (a + b) * (1 + 1e-12):
            raise ConfigError(f"{where}: inertia {list(inertia)} is not a rigid body's: {k} ({c:g}) exceeds the sum of "
                              f"the other two ({a + b:g}; the triangle inequality of principal moments)")


def check_geometry(rob: Robot, where: str, pose=None) -> None:
    """Refuse a robot its cables cannot move, at `pose` (default: home): coincident cables,
    a cable of zero length, or a structure matrix of rank below m (coincident, collinear or
    coplanar anchors)."""
    pose = np.asarray(rob.home if pose is None else pose, dtype=float)
    A, B = rob.A, rob.B
    for i in range(rob.n):
        for j in range(i):
            if np.allclose(A[i], A[j], rtol=0, atol=1e-9) and np.allclose(B[i], B[j], rtol=0, atol=1e-9):
                raise ConfigError(f"{where}: cables {j + 1} and {i + 1} have the same anchor"
                                  + (" and attachment" if rob.rigid else "") + ": they are one cable")
    L = np.linalg.norm(rob.cable_vectors(pose), axis=-1)
    scale = max(float(np.ptp(A, axis=0).max()), 1e-9)
    short = np.flatnonzero(L < 1e-6 * scale)
    if len(short):
        raise ConfigError(f"{where}: cable {int(short[0]) + 1} has zero length at the pose "
                          f"{tuple(round(float(v), 6) for v in pose)} (its anchor is where its attachment is)")
    W = rob.structure_matrix(pose)
    sv = np.linalg.svd(W, compute_uv=False)
    rank = int(np.sum(sv > 1e-9 * max(1.0, float(sv[0]))))
    if rank < rob.m:
        raise ConfigError(f"{where}: cables: the structure matrix at the pose {tuple(round(float(v), 6) for v in pose)} "
                          f"has rank {rank} < {rob.m}: the anchors are coincident, collinear or coplanar, so the cables "
                          f"cannot move the platform in every coordinate {rob.coords}")


def default_bounds(anchors, npos: int) -> tuple:
    """The anchors' box over the position coordinates; a flat direction (all anchors at one
    height) reaches the floor z = 0."""
    A = np.asarray(anchors, dtype=float)
    lo, hi = A.min(axis=0)[:npos], A.max(axis=0)[:npos]
    lo = np.where(hi - lo < 1e-9, np.minimum(0.0, lo), lo)
    return (tuple(map(float, lo)), tuple(map(float, hi)))


@lru_cache(maxsize=64)
def _load_file(path: str, mtime: float) -> Robot:
    p = Path(path)
    return _from_dict(read_document(p, "robot file", "toml"), p.stem, path)


@lru_cache(maxsize=32)
def _load_foreign(spec: str, stamp: tuple) -> Robot:
    d = formats.read_foreign(spec)
    return _from_dict(d, str(d.get("name", "robot")), spec)


def foreign_stamp(spec: str) -> tuple:
    """The mtimes of the files a caspr:/wirex: spec reads (a changed file is read again)."""
    kind, _, rest = spec.partition(":")
    if kind == "caspr":
        files = formats.caspr_files(rest)[:2]
    else:
        files = (Path(rest),)
    return tuple((str(Path(f).resolve()), Path(f).stat().st_mtime if Path(f).is_file() else -1.0) for f in files)


_PINNED: dict = {}  # spec -> [robot, the copy's (name, bytes), depth]: what a run in progress loaded


@contextlib.contextmanager
def pinned(spec: str):
    """While inside, `load_robot(spec)` (in this process and the processes it forks) is the
    robot loaded on entry and `copy_robot_file` copies the bytes read then: a run finishes
    with the robot it began with, whatever happens to the user's file meanwhile. Nests."""
    entry = _PINNED.get(spec)
    if entry is None:
        rob = load_robot(spec)
        entry = _PINNED[spec] = [rob, _copy_bytes(spec, rob), 0]
    entry[2] += 1
    try:
        yield entry[0]
    finally:
        entry[2] -= 1
        if entry[2] == 0:
            _PINNED.pop(spec, None)


def load_robot(spec: str = DEFAULT_ROBOT) -> Robot:
    """A library robot by name, a robot file (path ending in .toml), or another tool's model
    as it is: caspr:PATH[#CABLE_SET] (a CASPR model folder or its bodies/cables pair),
    wirex:FILE.wcrfx (model.formats)."""
    if not isinstance(spec, str) or not spec:
        raise ConfigError(f"--robot must be a library name ({', '.join(library())}) or a FILE.toml, got {spec!r}")
    if spec in _PINNED:
        return _PINNED[spec][0]
    if spec.startswith(("caspr:", "wirex:")):
        return _load_foreign(spec, foreign_stamp(spec))
    if spec.endswith(".toml") or "/" in spec:
        p = Path(spec)
        if not p.is_file():
            raise ConfigError(f"--robot {spec}: no such robot file")
        return _load_file(str(p.resolve()), p.stat().st_mtime)
    p = library_file(spec)
    if p is None:
        raise ConfigError(f"--robot {spec!r} is not in the library ({', '.join(library())}, and the field's robots "
                          "that python -m cddr_mj.robots list shows); or give a FILE.toml")
    return _load_file(str(p), p.stat().st_mtime)


# --- a run's own copy ---------------------------------------------------------------------
COPY_DIR = "robot"  # a run or study directory keeps the robot file it ran in this folder


def _copy_bytes(spec: str, rob: Robot) -> tuple[str, bytes]:
    """The robot file's copy: its name and bytes (another tool's files: our TOML of them)."""
    if spec.startswith(("caspr:", "wirex:")):
        return f"{rob.name}.toml", formats.to_toml(formats.read_foreign(spec)).encode()
    src = Path(rob.path)
    return src.name, src.read_bytes()


def copy_robot_file(spec: str, directory: Path) -> dict:
    """Copy the robot file that `spec` names into `directory`/robot/ (its own file name, so
    its name is unchanged) and return config.json's record of it: the copy, what was given,
    and the copy's SHA-256."""
    name, data = _PINNED[spec][1] if spec in _PINNED else _copy_bytes(spec, load_robot(spec))
    dest = Path(directory) / COPY_DIR
    dest.mkdir(exist_ok=True)
    (dest / name).write_bytes(data)
    return {"copy": f"{COPY_DIR}/{name}", "given": spec, "sha256": hashlib.sha256(data).hexdigest()}


def robot_of_copy(spec: str, directory: Path, record: dict | None) -> str:
    """The robot a run directory ran, as a spec for load_robot: the library name when the
    library's file is still its copy byte for byte, else the copy itself (never the file
    the user gave, which may have changed or gone). Directories without a copy (before
    version 0.4) keep `spec`."""
    if not record:
        return spec
    copy = Path(directory) / str(record.get("copy", ""))
    if not copy.is_file() or copy.suffix != ".toml":
        raise ConfigError(f"{directory}: its copy of the robot file ({record.get('copy')!r}) is missing; "
                          "the run directory is incomplete")
    lib = library_file(spec) if "/" not in spec and not spec.endswith(".toml") and ":" not in spec else None
    if lib is not None and lib.read_bytes() == copy.read_bytes():
        return spec
    return str(copy.resolve())
