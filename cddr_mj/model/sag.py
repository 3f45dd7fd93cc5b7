"""Sagging cables on a robot: each cable an elastic catenary (model.catenary) from its anchor
to its attachment in the vertical plane through both, for a whole pose.

- `hold(robot, pose, density, ea)`: the unstretched lengths and tensions that hold a pose,
  and the structure matrix whose columns are each cable's pull at its platform end (its end
  tangent, not the chord): the band's distribution with straight cables, corrected by the
  least change that makes the end tangents carry the wrench, the cables solved for the
  corrected tensions until the two agree (the null space keeps the straight choice).
- `for_tensions(robot, pose, t, density, ea)`: the cables that pull with given tensions at
  the platform end (their lengths, anchor tensions and end tangents).
- `settle(robot, L0, density, ea, pose)`: where the platform rests for given unstretched
  lengths (the forces of the catenaries balance its weight), by Newton's method.
- `sag_error(robot, density, ea)`: the sag-induced pose error at home: the winches set the
  lengths that hold home with straight massless cables of the same EA (L0 = L/(1 + t/EA),
  t the band's distribution), and the heavy cables let the platform settle elsewhere.

`density` (kg/m) and `ea` (N) are one number for every cable or one per cable. Without
gravity, or with a density of 0, every cable is straight."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cddr_mj.model import catenary, tension
from cddr_mj.model.robot import WRENCH_ROWS, Robot


def _per_cable(name: str, v, n: int) -> np.ndarray:
    a = np.broadcast_to(np.asarray(v, dtype=float), (n,)).copy()
    if not np.all(np.isfinite(a)) or np.any(a < 0):
        raise ValueError(f"{name} must be finite and >= 0 for every cable, got {v!r}")
    return a


@dataclass(frozen=True)
class SagState:
    """A pose's cables: unstretched lengths L0 (n,), the tensions at the platform and at the
    anchor (n,), the structure matrix of the end tangents W (m, n), and the solved cables."""

    L0: np.ndarray
    platform_tension: np.ndarray
    anchor_tension: np.ndarray
    W: np.ndarray
    cables: tuple

    def shapes(self, robot: Robot, pose, k: int = 21) -> np.ndarray:
        """(n, k, 3) points along each cable, anchor to platform, in the world frame."""
        B = robot.attachment_points(np.asarray(pose, dtype=float))
        out = np.empty((robot.n, k, 3))
        for i, c in enumerate(self.cables):
            if c is None:  # straight
                out[i] = robot.A[i] + np.linspace(0.0, 1.0, k)[:, None] * (B[i] - robot.A[i])
                continue
            _, _, ex, ez = catenary.plane(robot.A[i], B[i], robot.gravity)
            xz = c.shape(k)
            out[i] = robot.A[i] + xz[:, :1] * ex + xz[:, 1:] * ez
        return out


def _pulls(robot: Robot, pose, L0, w, EA):
    """The force (n, 3) each cable exerts on the platform at `pose`, and the solved cables
    (None: straight, where the cable weighs nothing or no gravity acts)."""
    B = robot.attachment_points(pose)
    f = np.empty((robot.n, 3))
    solved = []
    for i in range(robot.n):
        d = robot.A[i] - B[i]
        L = float(np.linalg.norm(d))
        if w[i] == 0.0:
            t = EA[i] * max(L / L0[i] - 1.0, 0.0)
            f[i] = t * d / L
            solved.append(None)
            continue
        x, z, ex, ez = catenary.plane(robot.A[i], B[i], robot.gravity)
        c = catenary.cable(x, z, L0[i], w[i], EA[i])
        px, pz = c.platform_pull
        f[i] = px * ex + pz * ez
        solved.append(c)
    return f, solved


def _wrench_matrix(robot: Robot, pose, f) -> np.ndarray:
    """(m, n): column i the wrench of a unit force along f_i at attachment i."""
    u = f / np.linalg.norm(f, axis=-1, keepdims=True)
    full = np.zeros((6, robot.n))
    full[:3] = u.T
    if robot.rigid:
        rb = robot.rotated_attachments(np.asarray(pose, dtype=float))
        full[3:] = np.cross(rb, u).T
    return full[list(WRENCH_ROWS[robot.motion])]


def _weight_per_length(robot: Robot, density) -> np.ndarray:
    return _per_cable("density", density, robot.n) * float(np.linalg.norm(robot.gravity))


def for_tensions(robot: Robot, pose, t, density, ea, guess=None) -> SagState:
    """The cables that pull the platform at `pose` with the tensions t (n,) at its end: their
    unstretched lengths, anchor tensions and end tangents (W), each cable from its `guess`
    (a SagState near this one: Newton's method from its cables) where given. ValueError
    where a cable has no solution."""
    pose, t = np.asarray(pose, dtype=float), np.asarray(t, dtype=float)
    w, EA = _weight_per_length(robot, density), _per_cable("ea", ea, robot.n)
    B = robot.attachment_points(pose)
    cables, f = [], np.empty((robot.n, 3))
    for i in range(robot.n):
        dv = robot.A[i] - B[i]
        if w[i] == 0.0:
            cables.append(None)
            f[i] = t[i] * dv / float(np.linalg.norm(dv))
            continue
        x, z, ex, ez = catenary.plane(robot.A[i], B[i], robot.gravity)
        c = catenary.for_tension(x, z, float(t[i]), float(w[i]), float(EA[i]),
                                 guess=guess.cables[i] if guess is not None else None)
        cables.append(c)
        px, pz = c.platform_pull
        f[i] = px * ex + pz * ez
    L0 = np.array([np.linalg.norm(robot.A[i] - B[i]) / (1.0 + t[i] / EA[i]) if c is None else c.L0
                   for i, c in enumerate(cables)])
    ta = np.array([t[i] if c is None else c.anchor_tension for i, c in enumerate(cables)])
    return SagState(L0, t, ta, _wrench_matrix(robot, pose, f), tuple(cables))


def per_cable_text(v, unit: str) -> str:
    """One value for every cable ("0.05 kg/m"), or each cable's ("0.05/0.1/… kg/m")."""
    v = np.asarray(v, dtype=float)
    return f"{v[0]:g} {unit}" if np.all(v == v[0]) else "/".join(f"{x:g}" for x in v) + f" {unit}"


def carry(robot: Robot, pose, t, wrench, density, ea, state: SagState | None = None, passes: int = 50,
          tol: float = 1e-9, clip=None) -> tuple[np.ndarray, SagState]:
    """The straight cables' tensions t (n,) corrected by the least change that makes the
    sagging cables' end tangents carry `wrench`: t_c = t + W_c⁺ (w − W_c t), W_c of the cables
    solved for t_c (from `state`, the cables of a nearby solution, where given; else solved
    for t first), for at most `passes` rounds until t_c moves less than tol (relative), each
    t_c within `clip` = (lo, hi) where given. The null space keeps t's choice: re-distributing
    over the end tangents alone feeds the sag back into it (with unequal cables it split the
    tensions apart). Returns (t_c, the cables of t_c); ValueError where a cable has none."""
    t = np.asarray(t, dtype=float)
    st = for_tensions(robot, pose, t, density, ea) if state is None else state
    tc = t
    for _ in range(passes):
        t_new = t + np.linalg.pinv(st.W) @ (wrench - st.W @ t)
        if clip is not None:
            t_new = np.clip(t_new, *clip)
        st = for_tensions(robot, pose, t_new, density, ea, st)
        done = np.max(np.abs(t_new - tc)) <= tol * max(1.0, float(np.max(np.abs(t_new))))
        tc = t_new
        if done:
            break
    return tc, st


def hold(robot: Robot, pose, density, ea, t_min: float | None = None, t_max: float | None = None,
         method: str = "closed_form", iterations: int = 50, tol: float = 1e-9, wrench=None) -> SagState:
    """The unstretched lengths and tensions that hold `pose` with sagging cables (module doc),
    against gravity or, where given, with the cables' wrench `wrench` (m,) on the platform;
    ValueError where the distribution or a cable has no solution."""
    pose = np.asarray(pose, dtype=float)
    w, EA = _weight_per_length(robot, density), _per_cable("ea", ea, robot.n)
    if np.any(EA <= 0):
        raise ValueError("ea must be > 0 for every cable")
    lo = robot.t_min if t_min is None else t_min
    hi = robot.t_max if t_max is None else t_max
    wrench = robot.gravity_wrench(pose) if wrench is None else np.asarray(wrench, dtype=float)
    d = tension.distribute(robot.structure_matrix(pose), wrench, lo, hi, method)
    if not bool(d.feasible):
        raise ValueError(f"no tension distribution holds the pose with sagging cables: {d.describe()}")
    t, st = carry(robot, pose, np.asarray(d.t, dtype=float), wrench, density, EA, passes=iterations, tol=tol)
    bad = np.flatnonzero((t < lo - tol * max(1.0, hi)) | (t > hi + tol * max(1.0, hi)))
    if bad.size:
        k = int(bad[0])
        raise ValueError(f"no tension distribution holds the pose with sagging cables: cable_{k + 1} would need "
                         f"{t[k]:.3g} N (t in [{lo:g}, {hi:g}] N)")
    return st


def residual(robot: Robot, pose, L0, w, EA) -> np.ndarray:
    """The net wrench (m,) on the platform at `pose`: the cables' minus what gravity needs."""
    f, _ = _pulls(robot, pose, L0, w, EA)
    return _wrench_matrix(robot, pose, f) @ np.linalg.norm(f, axis=-1) - robot.gravity_wrench(pose)


def settle(robot: Robot, L0, density, ea, pose, tol: float = 1e-10, iterations: int = 60) -> np.ndarray:
    """The pose near `pose` where cables of unstretched lengths L0 hold the platform at rest."""
    L0 = np.asarray(L0, dtype=float)
    w, EA = _weight_per_length(robot, density), _per_cable("ea", ea, robot.n)
    q = np.asarray(pose, dtype=float).copy()
    scale = max(float(np.max(robot.mass * np.abs(robot.gravity))), 1e-9)
    for _ in range(iterations):
        r = residual(robot, q, L0, w, EA)
        if np.max(np.abs(r)) < tol * scale:
            return q
        J = np.empty((robot.m, robot.m))
        h = 1e-7 * max(1.0, float(np.max(np.abs(q[: robot.npos]))))
        for k in range(robot.m):
            dq = np.zeros(robot.m)
            dq[k] = h
            J[:, k] = (residual(robot, q + dq, L0, w, EA) - residual(robot, q - dq, L0, w, EA)) / (2 * h)
        q = q - np.linalg.solve(J, r)
    raise ValueError("the platform found no rest with these cable lengths")


def sag_error(robot: Robot, density, ea, pose=None) -> tuple[np.ndarray, SagState]:
    """The pose error (m,) that sag causes at `pose` (default home), where the platform rests
    less where it should (rest ⊖ pose), with the state the heavy cables settle in: lengths set
    for straight massless cables of the same EA, the platform at rest on the heavy ones (a
    sagging cable reaches less far: a suspended platform rises toward its anchors)."""
    q = np.asarray(robot.home if pose is None else pose, dtype=float)
    EA = _per_cable("ea", ea, robot.n)
    d = tension.distribute(robot.structure_matrix(q), robot.gravity_wrench(q), robot.t_min, robot.t_max)
    if not bool(d.feasible):
        raise ValueError(f"no tension distribution holds the pose: {d.describe()}")
    L0 = robot.lengths(q) / (1.0 + np.asarray(d.t, dtype=float) / EA)
    rest = settle(robot, L0, density, ea, q)
    w = _weight_per_length(robot, density)
    f, cables = _pulls(robot, rest, L0, w, EA)
    ten = np.linalg.norm(f, axis=-1)
    state = SagState(L0, ten, np.array([ten[i] if c is None else c.anchor_tension for i, c in enumerate(cables)]),
                     _wrench_matrix(robot, rest, f), tuple(cables))
    return robot.pose_error(rest, q), state
