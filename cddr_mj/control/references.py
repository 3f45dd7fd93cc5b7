"""References (scenarios) Pd(t), Pd_dot(t), vectorised over time, and their registry.

A reference is any class with `name`, an optional `Params` dataclass, a constructor
cls(params, duration) (cls(duration) without Params) and `__call__(t) -> (pd, pd_dot)`
for an array of times (shapes t.shape + (2,)). Optional: `points` (N, 2), the vertices
of its path (drawn in figures and video, checked against the workspace; without them
the reference is checked on the sample grid), `knots_t` (times where Pd_dot jumps, for
the continuous-control integration) and `label`.
"""

from __future__ import annotations

import csv
from dataclasses import dataclass
from pathlib import Path
from typing import ClassVar

import numpy as np

from cddr_mj.model.config import check_choices, coords, option, pair, points
from cddr_mj.core.documents import read_document
from cddr_mj.core.errors import ConfigError, PluginError, check_number
from cddr_mj.model.formats import read_caspr_trajectory
from cddr_mj.model.kinematics import check_workspace
from cddr_mj.model.rotations import euler_xyz_matrix, euler_xyz_omega, matrix_to_rotvec, rotvec_rate
from cddr_mj.core.registry import references


class PiecewiseLinear:
    """A piecewise-linear reference through `points` at the given knot times.

    Before the first knot and after the last it holds the end point. The velocity is the
    slope of the segment that contains t (right-continuous at knots).
    """

    def __init__(self, knots_t, points):
        self.knots_t = np.asarray(knots_t, dtype=float)
        self.points = np.asarray(points, dtype=float)
        seg = np.diff(self.knots_t)
        if np.any(seg <= 0):
            raise ConfigError("reference knot times must increase")
        self._vel = np.diff(self.points, axis=0) / seg[:, None] if len(seg) else np.zeros((0, self.points.shape[1]))

    def __call__(self, t):
        t = np.asarray(t, dtype=float)
        pd = np.stack([np.interp(t, self.knots_t, self.points[:, i]) for i in range(self.points.shape[1])], axis=-1)
        if len(self._vel) == 0:
            return pd, np.zeros_like(pd)
        idx = np.searchsorted(self.knots_t, t, side="right") - 1
        inside = (idx >= 0) & (idx < len(self._vel))
        vel = np.where(inside[..., None], self._vel[np.clip(idx, 0, len(self._vel) - 1)], 0.0)
        return pd, vel


class Reference(PiecewiseLinear):
    """Base class of the built-in references (nothing requires it)."""

    kind: ClassVar[str] = "reference"
    Params: ClassVar[type | None] = None


def _check_pair(name, p):
    if len(p) != 2:
        raise ConfigError(f"{name} must be an (x, y) pair")
    for v in p:
        check_number(name, v)


def _check_coords(name, p):
    """A point in a motion's coordinates: (x, y), (x, y, theta), (x, y, z) or all six."""
    if len(p) not in (2, 3, 6):
        raise ConfigError(f"{name} must have 2, 3 or 6 coordinates (x,y | x,y,theta | x,y,z | x,y,z,rx,ry,rz)")
    for v in p:
        check_number(name, v)


@dataclass(frozen=True)
class StepParams:
    target: tuple[float, ...] = option((0.2, -0.2), "--target", "step target in the robot's coordinates, m and rad "
                                       "(x and y alone: the others held at the start)", parse=coords, metavar="X,Y[,...]")

    def __post_init__(self):
        _check_coords("target", self.target)


@references.register
class Step(Reference):
    """Pd = target from t = 0 (paper Table 4: (0, 0) -> (0.2, -0.2))."""

    name = "step"
    label = "step"
    Params = StepParams
    help = "step: from --start to the target"
    point_name = "target"

    def __init__(self, params: StepParams, duration: float):
        super().__init__([0.0], [params.target])


@dataclass(frozen=True)
class SquareParams:
    side: float = option(0.4, "--side", "square side, m")
    center: tuple[float, float] = option((0.0, 0.0), "--center", "square centre, m", parse=pair, metavar="X,Y")
    direction: str = option("ccw", "--direction", "square direction", choices=("ccw", "cw"))

    def __post_init__(self):
        check_number("side", self.side, positive=True)
        _check_pair("center", self.center)
        check_choices(self)


def square_corners(p: SquareParams) -> np.ndarray:
    """Corners of the square in the order visited, starting at (cx + s/2, cy - s/2)."""
    h = p.side / 2.0
    cx, cy = p.center
    ccw = [(cx + h, cy - h), (cx + h, cy + h), (cx - h, cy + h), (cx - h, cy - h)]
    if p.direction == "cw":
        ccw = [ccw[0]] + ccw[1:][::-1]
    return np.array(ccw + [ccw[0]], dtype=float)


@references.register
class Square(Reference):
    """One lap of a square in the run's duration, corners at equal times (paper Table 5)."""

    name = "square"
    label = "square"
    Params = SquareParams
    help = "square: one lap of a square"
    point_name = "square corner"

    def __init__(self, params: SquareParams, duration: float):
        pts = square_corners(params)
        super().__init__(np.linspace(0.0, duration, len(pts)), pts)


@dataclass(frozen=True)
class WaypointsParams:
    points: tuple[tuple[float, ...], ...] = option((), "--points", "waypoints in the robot's coordinates, m (or "
                                                   "--points-file F.json)", parse=points, metavar="'X,Y;X,Y;...'")
    path_speed: float = option(0.01, "--path-speed", "waypoint path speed, m/s")

    def __post_init__(self):
        check_number("path speed", self.path_speed, positive=True)
        for p in self.points:
            _check_coords("every waypoint", p)
            for v in p:
                check_number("waypoint", v)
        if len({len(p) for p in self.points}) > 1:
            raise ConfigError("every waypoint must have the same number of coordinates")
        if len(self.points) < 1:
            raise ConfigError("the waypoints scenario needs at least one point (--points or --points-file)")


@references.register
class Waypoints(Reference):
    """Straight segments through the points at a constant path speed."""

    name = "waypoints"
    label = "waypoints"
    Params = WaypointsParams
    help = "waypoints: your points at a path speed"
    point_name = "waypoint"

    def __init__(self, params: WaypointsParams, duration: float):
        pts = np.asarray(params.points, dtype=float)
        # the path speed is along x and y (rotations and z ride along)
        seg = np.hypot(*np.diff(pts[:, :2], axis=0).T) if len(pts) > 1 else np.zeros(0)
        keep = np.concatenate([[True], seg > 0])
        pts, seg = pts[keep], seg[seg > 0]
        if len(pts) == 1:
            super().__init__([0.0], pts)
        else:
            super().__init__(np.concatenate([[0.0], np.cumsum(seg) / params.path_speed]), pts)


@dataclass(frozen=True)
class DisturbanceParams:
    target: tuple[float, float] = option((0.1, 0.0), "--hold-at", "disturbance scenario: the point held, m", parse=pair,
                                         metavar="X,Y")

    def __post_init__(self):
        _check_pair("hold-at", self.target)


@references.register
class Disturbance(Reference):
    """Go to a point, hold it, get pushed: a step to `target`, and by default (unless
    --disturbance is given) a 10 N push along +y for 0.3 s at t = 5 s and a 10 N push along
    -x for 0.3 s at t = 10 s. Run it for 15 s or more (--duration)."""

    name = "disturbance"
    label = "disturbance rejection"
    Params = DisturbanceParams
    help = "disturbance: go to a point, hold it, get pushed (10 N at 5 s and 10 s, or --disturbance)"
    point_name = "hold point"
    disturbances = ((5.0, 0.3, 0.0, 10.0), (10.0, 0.3, -10.0, 0.0))

    def __init__(self, params: DisturbanceParams, duration: float):
        super().__init__([0.0], [params.target])


@dataclass(frozen=True)
class TimedPointsParams:
    file: str = option("", "--reference-file", "CSV (t,x,y[,vx,vy[,ax,ay]]) or JSON ([[t, x, y, ...], ...]) of timed "
                       "points, with velocities and accelerations where the rows carry them; or a CASPR "
                       "trajectories file, FILE.xml#ID (its joint space: the robot's every coordinate)")

    def __post_init__(self):
        if not self.file:
            raise ConfigError("the timed-points reference needs --reference-file F.csv or F.json")


TIMED_COLUMNS = ("t", "x", "y", "vx", "vy", "ax", "ay")  # rows of 3, 5 or 7 of these


def read_timed_points(path: str) -> tuple[np.ndarray, np.ndarray]:
    """(t, xy) of a timed-points file (read_timed_rows), the positions alone."""
    data = read_timed_rows(path)
    return data[:, 0], data[:, 1:3]


def read_timed_rows(path: str) -> np.ndarray:
    """(N, 3 | 5 | 7) rows t, x, y[, vx, vy[, ax, ay]] from a CSV (a header line is allowed)
    or a JSON list of lists or of {"t", "x", "y"[, "vx", "vy"[, "ax", "ay"]]} rows."""
    p = Path(path)
    json_file = p.suffix.lower() == ".json"
    doc = read_document(p, "--reference-file", "json" if json_file else "text")
    try:
        if json_file:
            rows = [(r["t"], r["x"], r["y"], *(r[k] for k in TIMED_COLUMNS[3:] if k in r)) if isinstance(r, dict)
                    else tuple(r) for r in doc]
        else:
            rows = [r for r in csv.reader(doc.splitlines()) if r and r[0].strip()]
            if rows and not _is_number(rows[0][0]):
                rows = rows[1:]
        data = np.array([[float(v) for v in r] for r in rows], dtype=float)
    except (ValueError, TypeError, KeyError, csv.Error):  # csv.Error: e.g. a field beyond csv's size limit
        raise ConfigError(f"--reference-file {path} must hold rows of t, x, y numbers") from None
    if data.ndim != 2 or data.shape[1] not in (3, 5, 7) or len(data) < 1 or not np.all(np.isfinite(data)):
        raise ConfigError(f"--reference-file {path} must hold at least one row of 3, 5 or 7 finite numbers: t, x, y "
                          "[, vx, vy [, ax, ay]], every row alike")
    if np.any(np.diff(data[:, 0]) <= 0):
        raise ConfigError(f"--reference-file {path}: the times must increase")
    return data


def _hermite_coefficients(T: float, p0, v0, a0, p1, v1, a1) -> np.ndarray:
    """(6, k): the quintic p(s) = Σ c_j s^j on [0, T] with p, ṗ, p̈ given at both ends."""
    c0, c1, c2 = p0, v0, a0 / 2
    A = np.array([[T ** 3, T ** 4, T ** 5], [3 * T ** 2, 4 * T ** 3, 5 * T ** 4], [6 * T, 12 * T ** 2, 20 * T ** 3]])
    rhs = np.stack([p1 - (c0 + c1 * T + c2 * T * T), v1 - (c1 + 2 * c2 * T), a1 - 2 * c2])
    return np.vstack([c0, c1, c2, np.linalg.solve(A, rhs)])


def _polynomial(c):
    """s -> (p, ṗ, p̈) of the polynomial Σ c_j s^j (c (6, k))."""

    def f(s):
        s = s[..., None]
        return (sum(c[j] * s ** j for j in range(6)), sum(j * c[j] * s ** (j - 1) for j in range(1, 6)),
                sum(j * (j - 1) * c[j] * s ** (j - 2) for j in range(2, 6)))

    return f


def _is_number(s: str) -> bool:
    try:
        float(s)
        return True
    except ValueError:
        return False


def _cubic_coefficients(T: float, p0, v0, p1, v1) -> np.ndarray:
    """(6, k): the cubic with p and ṗ given at both ends of [0, T] (zeros above s³)."""
    c2 = (3 * (p1 - p0) / T - 2 * v0 - v1) / T
    c3 = (2 * (p0 - p1) / T + v0 + v1) / T ** 2
    z = np.zeros_like(p0)
    return np.vstack([p0, v0, c2, c3, z, z])


def caspr_segments(tr: dict) -> list:
    """The segments (t0, t1, f) of a CASPR trajectory (formats.read_caspr_trajectory) in its
    own coordinates: linear, cubic (q, q̇ at the knots), quintic (q, q̇, q̈ at the knots), or
    cubic with the average velocity (an interior knot's q̇ the mean of its two segments'
    slopes, 0 where they differ in sign; its ends' q̇ as given). Zero-length segments drop."""
    t, q, kind = tr["t"], tr["q"], tr["kind"]
    slopes = [(q[i + 1] - q[i]) / (t[i + 1] - t[i]) if t[i + 1] > t[i] else np.zeros_like(q[i]) for i in range(len(t) - 1)]
    if kind == "cubic_spline_average_velocity_trajectory":
        v = [np.asarray(tr["q_dot"][0], dtype=float)]
        for a, b in zip(slopes[:-1], slopes[1:]):
            v.append(np.where(np.sign(a) == np.sign(b), (a + b) / 2, 0.0))
        v.append(np.asarray(tr["q_dot"][-1], dtype=float))
    segments = []
    for i in range(len(t) - 1):
        T = t[i + 1] - t[i]
        if T <= 0:
            continue
        if kind == "linear_spline_trajectory":
            z = np.zeros_like(q[i])
            c = np.vstack([q[i], slopes[i], z, z, z, z])
        elif kind == "quintic_spline_trajectory":
            c = _hermite_coefficients(T, q[i], np.asarray(tr["q_dot"][i]), np.asarray(tr["q_ddot"][i]), q[i + 1],
                                      np.asarray(tr["q_dot"][i + 1]), np.asarray(tr["q_ddot"][i + 1]))
        elif kind == "cubic_spline_trajectory":
            c = _cubic_coefficients(T, q[i], np.asarray(tr["q_dot"][i]), q[i + 1], np.asarray(tr["q_dot"][i + 1]))
        else:
            c = _cubic_coefficients(T, q[i], v[i], q[i + 1], v[i + 1])
        segments.append((t[i], t[i + 1], _polynomial(c)))
    return segments


class CasprPath:
    """A CASPR joint trajectory as our pose: q, q̇, q̈ as the file defines them, mapped to the
    robot's coordinates (positions as they are; a spatial body's Euler XYZ angles as our
    rotation vector, its rate ṙ from the angles' ω, r̈ by central differences of ṙ)."""

    H = 1e-6  # s: the central difference of ṙ

    def __init__(self, tr: dict):
        self.tr, self.k = tr, tr["q"].shape[1]
        self.segments = caspr_segments(tr)

    def _q(self, t):
        return piecewise(t, self.tr["q"][0], self.segments)

    def _rates(self, t):
        q, qd, qdd = self._q(t)
        if self.k != 6:
            return q, qd, qdd
        r = matrix_to_rotvec(euler_xyz_matrix(q[..., 3:6]))
        rdot = rotvec_rate(r, euler_xyz_omega(q[..., 3:6], qd[..., 3:6]))
        return np.concatenate([q[..., :3], r], axis=-1), np.concatenate([qd[..., :3], rdot], axis=-1), qdd

    def __call__(self, t):
        """(pose, pose rate, pose acceleration) at the times t."""
        pose, rate, qdd = self._rates(t)
        if self.k != 6:
            return pose, rate, qdd
        t = np.asarray(t, dtype=float)
        hi, lo = self._rates(t + self.H)[1], self._rates(np.maximum(t - self.H, 0.0))[1]
        rddot = (hi[..., 3:6] - lo[..., 3:6]) / ((t + self.H) - np.maximum(t - self.H, 0.0))[..., None]
        return pose, rate, np.concatenate([qdd[..., :3], rddot], axis=-1)


@references.register
class TimedPoints(Reference):
    """Straight segments through timed points read from a file; holds the ends. Or a CASPR
    trajectory, FILE.xml#ID: its splines as the file defines them."""

    name = "timed"
    label = "timed points"
    Params = TimedPointsParams
    help = "timed: points at given times from --reference-file (CSV t,x,y or JSON)"
    point_name = "timed point"

    def __init__(self, params: TimedPointsParams, duration: float):
        self.caspr = None
        if ".xml" in params.file.lower():
            self.caspr = CasprPath(read_caspr_trajectory(params.file))
            step = self.caspr.tr["time_step"]  # the path's points: the curve at the file's own step
            ts = np.append(np.arange(0.0, self.caspr.tr["t"][-1], step), self.caspr.tr["t"][-1])
            super().__init__(ts, self.caspr(ts)[0])
            self.given_rates = True
            return
        data = read_timed_rows(params.file)
        super().__init__(data[:, 0], data[:, 1:3])
        self.given_rates = data.shape[1] > 3  # rows with velocities (and accelerations): a quintic through them
        if self.given_rates:
            v = data[:, 3:5]
            a = data[:, 5:7] if data.shape[1] == 7 else np.zeros_like(v)
            t = self.knots_t
            self._segments = [(t[i], t[i + 1], _polynomial(_hermite_coefficients(
                t[i + 1] - t[i], self.points[i], v[i], a[i], self.points[i + 1], v[i + 1], a[i + 1])))
                for i in range(len(t) - 1)]

    @staticmethod
    def start_pose(params: TimedPointsParams):
        """A CASPR trajectory starts where its first point is (as CASPR's runs do); a file of
        rows starts at the run's start (the robot's home unless --start)."""
        if ".xml" not in params.file.lower():
            return None
        return CasprPath(read_caspr_trajectory(params.file))(np.zeros(1))[0][0]

    def _all(self, t):
        if self.caspr is not None:
            return self.caspr(t)
        return piecewise(t, self.points[0], self._segments)

    def __call__(self, t):
        if not self.given_rates:
            return super().__call__(t)
        pos, vel, _ = self._all(t)
        return pos, vel

    def acceleration(self, t):
        if not self.given_rates:
            return np.zeros_like(np.asarray(super().__call__(t)[1]))
        return self._all(t)[2]


@dataclass(frozen=True)
class CircleParams:
    radius: float = option(0.1, "--radius", "circle radius, m")
    center: tuple[float, float] = option((0.0, 0.0), "--circle-center", "circle centre, m", parse=pair, metavar="X,Y")
    period: float = option(10.0, "--period", "time of one lap at full speed, s")
    ramp: float = option(2.0, "--ramp", "ramp-in, s: the radius grows from 0 and the angular speed from rest, "
                         "both as the quintic 10τ³ − 15τ⁴ + 6τ⁵ (smooth in position, velocity and acceleration)")
    direction: str = option("ccw", "--circle-direction", "circle direction", choices=("ccw", "cw"))

    def __post_init__(self):
        check_number("radius", self.radius, positive=True)
        _check_pair("circle centre", self.center)
        check_number("period", self.period, positive=True)
        check_number("ramp", self.ramp, nonnegative=True)
        check_choices(self)


def _smooth(tau):
    """The quintic rest-to-rest blend s(τ) = 10τ³ − 15τ⁴ + 6τ⁵ on [0, 1] (0 before, 1 after)
    and its first and second derivatives in τ."""
    tau = np.clip(np.asarray(tau, dtype=float), 0.0, 1.0)
    s = tau ** 3 * (10 - 15 * tau + 6 * tau ** 2)
    ds = 30 * tau ** 2 * (1 - tau) ** 2
    dds = 60 * tau * (1 - tau) * (1 - 2 * tau)
    return s, ds, dds


def piecewise(t, first, segments):
    """(pos, vel, acc) at the times t of a path of segments (t0, t1, f), f(s) -> (pos, vel,
    acc) for s in [0, t1 − t0]: before the first segment it holds `first` at rest; a segment
    governs from its t0 on (a later one from its own), its end is held at rest after t1."""
    t = np.asarray(t, dtype=float)
    first = np.asarray(first, dtype=float)
    pos = np.broadcast_to(first, t.shape + first.shape).copy()
    vel, acc = np.zeros_like(pos), np.zeros_like(pos)
    for i, (t0, t1, f) in enumerate(segments):
        p, v, a = f(np.clip(t - t0, 0.0, t1 - t0))
        sel = (t >= t0)[..., None]
        moving = sel & ((t < t1) if i < len(segments) - 1 else (t <= t1))[..., None]
        pos = np.where(sel, p, pos)
        vel = np.where(moving, v, np.where(sel, 0.0, vel))
        acc = np.where(moving, a, np.where(sel, 0.0, acc))
    return pos, vel, acc


class Smooth:
    """A reference that knows its acceleration: `_all(t) -> (pos, vel, acc)` gives both calls."""

    def __call__(self, t):
        pos, vel, _ = self._all(t)
        return pos, vel

    def acceleration(self, t):
        return self._all(t)[2]


@references.register
class Circle(Smooth):
    """A circle about `center`: from the centre, the radius and the angular speed 2π/period
    ramp in together over `ramp` s (quintic blends), then laps at constant speed. Gives
    the acceleration too (`acceleration`), for model-based controllers."""

    kind = "reference"
    name = "circle"
    label = "circle"
    Params = CircleParams
    help = "circle: laps of a circle, ramped in from its centre"
    point_name = "circle point"

    def __init__(self, params: CircleParams, duration: float):
        self.p = params
        n = 361
        t = np.linspace(0.0, duration, max(n, int(duration / params.period * 90) + 2))
        self.points = self(t)[0]  # the path, drawn and checked against the workspace

    def _polar(self, t):
        p = self.p
        t = np.asarray(t, dtype=float)
        om = 2 * np.pi / p.period * (1.0 if p.direction == "ccw" else -1.0)
        if p.ramp > 0:
            s, ds, dds = _smooth(t / p.ramp)
            # φ = Ω ∫ s dt: ∫ over the ramp of s(τ) T dτ = T (2.5τ⁴ − 3τ⁵ + τ⁶), then Ω (t − T/2)
            tau = np.clip(t / p.ramp, 0.0, 1.0)
            integ = p.ramp * tau ** 4 * (2.5 - 3 * tau + tau ** 2) + np.maximum(t - p.ramp, 0.0)
            phi, dphi, ddphi = om * integ, om * s, om * ds / p.ramp
            rho, drho, ddrho = p.radius * s, p.radius * ds / p.ramp, p.radius * dds / p.ramp ** 2
        else:
            phi, dphi, ddphi = om * t, np.full_like(t, om), np.zeros_like(t)
            rho, drho, ddrho = np.full_like(t, p.radius), np.zeros_like(t), np.zeros_like(t)
        return phi, dphi, ddphi, rho, drho, ddrho

    def _all(self, t):
        phi, dphi, ddphi, rho, drho, ddrho = self._polar(t)
        u = np.stack([np.cos(phi), np.sin(phi)], axis=-1)
        v = np.stack([-np.sin(phi), np.cos(phi)], axis=-1)
        c = np.asarray(self.p.center, dtype=float)
        pos = c + rho[..., None] * u
        vel = drho[..., None] * u + (rho * dphi)[..., None] * v
        acc = (ddrho - rho * dphi ** 2)[..., None] * u + (2 * drho * dphi + rho * ddphi)[..., None] * v
        return pos, vel, acc



# --- profiles: how a piecewise-linear reference moves along its segments (config.PROFILES) -------


def _double_s(D: float, v: float, a: float, j: float) -> list[tuple[float, float]]:
    """The time-optimal rest-to-rest motion over a distance D under |ṡ| <= v, |s̈| <= a,
    |s⃛| <= j: its phases as (duration, jerk). The peak speed is v, or the largest that fits
    in D (found by bisection: the distance of the acceleration and deceleration phases
    grows with the peak speed)."""

    def ramp(vp):  # (jerk time, constant-acceleration time) of reaching vp from rest
        tj = min(a / j, np.sqrt(vp / j))
        ap = j * tj
        return tj, max(vp / ap - tj, 0.0)

    def dist(vp):
        tj, tc = ramp(vp)
        return vp * (2 * tj + tc)  # accelerate and decelerate: vp times the ramp's duration

    if D <= 0:
        return []
    if dist(v) <= D:
        vp, cruise = v, (D - dist(v)) / v
    else:
        lo, hi = 0.0, v
        for _ in range(200):
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if dist(mid) < D else (lo, mid)
        vp, cruise = 0.5 * (lo + hi), 0.0
    tj, tc = ramp(vp)
    acc = [(tj, j), (tc, 0.0), (tj, -j)]
    return acc + [(cruise, 0.0)] + [(d, -jj) for d, jj in acc]


class _JerkPath:
    """s(t) of piecewise-constant jerk phases, from rest at s = 0."""

    def __init__(self, phases):
        self.t0, self.state, self.jerk = [], [], []
        t, s, v, a = 0.0, 0.0, 0.0, 0.0
        for d, jj in phases:
            if d <= 0:
                continue
            self.t0.append(t)
            self.state.append((s, v, a))
            self.jerk.append(jj)
            s, v, a = s + v * d + a * d * d / 2 + jj * d ** 3 / 6, v + a * d + jj * d * d / 2, a + jj * d
            t += d
        self.T = t

    def __call__(self, t):
        t = np.clip(np.asarray(t, dtype=float), 0.0, self.T)
        out = np.zeros((3,) + t.shape)
        if not self.t0:
            return out
        k = np.clip(np.searchsorted(np.asarray(self.t0), t, side="right") - 1, 0, len(self.t0) - 1)
        s0, v0, a0 = (np.asarray(x)[k] for x in zip(*self.state))
        jj = np.asarray(self.jerk)[k]
        d = t - np.asarray(self.t0)[k]
        out[0] = s0 + v0 * d + a0 * d * d / 2 + jj * d ** 3 / 6
        out[1] = v0 + a0 * d + jj * d * d / 2
        out[2] = a0 + jj * d
        return out


class Wrapping:
    """A reference built on another (`self.ref`): the other's own attributes (name,
    point_name, a user's) read through."""

    def __getattr__(self, name: str):
        if name == "ref" or name.startswith("__"):  # copying, unpickling: no reference yet
            raise AttributeError(name)
        return getattr(self.ref, name)


class Profiled(Smooth, Wrapping):
    """A piecewise-linear reference moved along each segment rest to rest: `quintic`, the
    blend 10τ³ − 15τ⁴ + 6τ⁵ over the segment's time (`move_time` each when given), or
    `scurve`, the time-optimal jerk-limited motion under v_max, a_max, j_max (the segment
    then takes its own time). The motion starts where the robot starts: a lead-in segment of
    move_time (default 2 s) to the path's first point (a step: its whole motion).
    Gives position, velocity and acceleration; `linear` is not wrapped at all (today's
    reference, bit for bit)."""

    def __init__(self, ref, profile: str, start, move_time=None, limits=None, duration=None):
        pts = np.asarray(ref.points, dtype=float)
        knots = np.asarray(ref.knots_t, dtype=float)
        if move_time is not None:
            knots = knots[0] + np.arange(len(pts)) * float(move_time)
        lead = 2.0 if move_time is None else float(move_time)
        s0 = np.asarray(start, dtype=float)[: pts.shape[1]]
        if len(pts) == 1 or not np.allclose(s0, pts[0], rtol=0, atol=1e-12):
            # from where the robot starts: a lead-in segment to the path's first point (a
            # step: the whole motion), the path's own segments after it
            pts = np.vstack([s0, pts])
            span = knots[-1] - knots[0]
            if duration is not None and len(knots) > 1 and abs(knots[-1] - duration) < 1e-9 and duration > lead:
                # a path timed to the run (the square's lap): its segments share what the lead-in leaves
                knots = lead + (knots - knots[0]) * ((duration - lead) / span)
            else:
                knots = knots + lead - knots[0]
            knots = np.concatenate([[0.0], knots])
        self.ref, self.profile = ref, profile
        self.segments = []  # (t0, t1, s -> (pos, vel, acc))
        t0 = float(knots[0])
        for i in range(len(pts) - 1):
            dp = pts[i + 1] - pts[i]
            if profile == "scurve":
                v, a, j = limits
                D = float(np.linalg.norm(dp[:2])) or float(np.linalg.norm(dp))
                path = _JerkPath(_double_s(D, v, a, j))
                T, f = path.T, _along(pts[i], dp / D if D > 0 else dp * 0, path)
            else:
                T = float(knots[i + 1] - knots[i])
                f = _along(pts[i], dp, lambda s, T=T: (lambda b: (b[0], b[1] / T, b[2] / T ** 2))(_smooth(s / T)))
            self.segments.append((t0, t0 + T, f))
            t0 += T
        self.points = pts
        self.knots_t = np.array([s[0] for s in self.segments] + [t0])

    def _all(self, t):
        return piecewise(t, self.points[0], self.segments)


def _along(p0, dp, path):
    """s -> (pos, vel, acc) of a straight segment p0 + σ(s) dp, path(s) -> (σ, σ̇, σ̈)."""

    def f(s):
        sg, dsg, ddsg = path(s)
        return p0 + sg[..., None] * dp, dsg[..., None] * dp, ddsg[..., None] * dp

    return f


def profiled(ref, sc):
    """The reference of a scenario with its profile applied (linear: `ref` itself)."""
    prof = getattr(sc, "profile", "linear")
    if prof == "linear":
        return ref
    if getattr(ref, "given_rates", False):
        raise ConfigError(f"--profile {prof}: the --reference-file rows give their own velocities; drop --profile")
    if not (hasattr(ref, "points") and hasattr(ref, "knots_t")):
        raise ConfigError(f"--profile {prof}: the {sc.name} reference is not a path of segments (step, square, "
                          "waypoints, timed take a profile)")
    return Profiled(ref, prof, sc.start if sc.start is not None else np.zeros(2), sc.move_time,
                    (sc.v_max, sc.a_max, sc.j_max), sc.duration)


def reference_acceleration(ref, t) -> np.ndarray:
    """q̈_d at the times t: the reference's `acceleration` where it has one, else zero (a
    piecewise-linear path's acceleration is zero between its corners)."""
    acc = getattr(ref, "acceleration", None)
    if acc is not None:
        return np.asarray(acc(t), dtype=float)
    return np.zeros_like(np.asarray(ref(t)[1], dtype=float))


_BUILT: list[tuple] = []  # (scenario, class, reference) of late: one build per scenario object


def check_output(ref, cls) -> None:
    """Refuse, in one line, a user's reference whose output at an array of times is not two
    arrays (len(t), k) with 2 <= k (pd and pd_dot); a reference that raises is a PluginError."""
    t = np.array([0.0, 0.05])
    try:
        out = ref(t)
    except ConfigError:
        raise
    except Exception as exc:
        raise PluginError(f"your reference {cls.__name__} raised {type(exc).__name__} when called with an array of "
                          f"times: {exc}") from exc
    try:
        pd, pd_dot = out
        pd, pd_dot = np.asarray(pd, dtype=float), np.asarray(pd_dot, dtype=float)
        ok = pd.ndim == 2 and pd.shape == pd_dot.shape and pd.shape[0] == len(t) and pd.shape[1] >= 2
    except (TypeError, ValueError):
        ok = False
    if not ok:
        got = type(out).__name__ if not isinstance(out, tuple) else f"a tuple of {len(out)}: " + ", ".join(
            f"shape {np.shape(x)}" for x in out)
        raise ConfigError(f"your reference {cls.__name__} returned {got} for {len(t)} times: it must return "
                          f"(pd, pd_dot), each an array ({len(t)}, k) with k >= 2 coordinates")


def make_reference(sc):
    """The reference object of a ScenarioConfig, built once per scenario object (a
    reference is a function of t; the runs, figures and video of one config share it, and a
    `timed` reference reads its file once)."""
    name = references.resolve(sc.kind)
    cls = references.get(name)
    for s, c, obj in _BUILT:
        if s is sc and c is cls:
            return obj
    obj = (references.make(name, sc.params, sc.duration) if getattr(cls, "Params", None) is not None
           else references.make(name, sc.duration))
    if not cls.__module__.startswith("cddr_mj."):
        check_output(obj, cls)
    obj = profiled(obj, sc)
    _BUILT.append((sc, cls, obj))
    del _BUILT[:-16]
    return obj


class Lifted(Wrapping):
    """A reference in the robot's m coordinates: a reference that gives fewer (x, y: the
    built-ins on any robot) holds the others at the start pose's, their rate 0."""

    def __init__(self, ref, start, m: int):
        self.ref, self.start, self.m = ref, np.asarray(start, dtype=float), m
        pts = getattr(ref, "points", None)
        if pts is not None:
            self.points = self._lift(np.asarray(pts, dtype=float))
        if hasattr(ref, "knots_t"):
            self.knots_t = ref.knots_t

    def _lift(self, a: np.ndarray) -> np.ndarray:
        k = a.shape[-1]
        if k == self.m:
            return a
        if k > self.m:
            raise ConfigError(f"the reference has {k} coordinates; this robot has {self.m}")
        rest = np.broadcast_to(self.start[k:], a.shape[:-1] + (self.m - k,))
        return np.concatenate([a, rest], axis=-1)

    def acceleration(self, t):
        acc = reference_acceleration(self.ref, t)
        if acc.shape[-1] == self.m:
            return acc
        return np.concatenate([acc, np.zeros(acc.shape[:-1] + (self.m - acc.shape[-1],))], axis=-1)

    def __call__(self, t):
        pd, pd_dot = self.ref(t)
        pd, pd_dot = np.asarray(pd, dtype=float), np.asarray(pd_dot, dtype=float)
        if pd.shape[-1] == self.m:
            return pd, pd_dot
        return self._lift(pd), np.concatenate([pd_dot, np.zeros(pd_dot.shape[:-1] + (self.m - pd_dot.shape[-1],))],
                                              axis=-1)


def run_reference(cfg):
    """The reference of a run in its robot's coordinates (x, y drawn, the others held at
    the start's; a reference of every coordinate, such as the paper robot's x, y, as it is)."""
    return Lifted(make_reference(cfg.scenario), cfg.scenario.start, cfg.robot.geometry.m)


def path_points(ref, duration: float, ts: float) -> np.ndarray:
    """The vertices of a reference's path: its `points`, or its samples."""
    pts = getattr(ref, "points", None)
    if pts is not None:
        return np.asarray(pts, dtype=float)
    n = max(1, int(round(duration / ts)))
    return np.asarray(ref(np.arange(n + 1) * ts)[0], dtype=float)


def check_reference(sc, ts: float, anchors, margin: float) -> None:
    """Refuse, before simulating, a reference with a point outside the workspace.
    Segments between points inside a rectangle stay inside it; the anchor margin is
    checked along each segment too."""
    check_workspace(sc.start, anchors, margin, what="start")
    ref = make_reference(sc)
    name = references.resolve(sc.kind)
    what = getattr(references.get(name), "point_name", None) or f"{name} reference point"
    pts = path_points(ref, sc.duration, ts)
    for p in pts:
        check_workspace(p, anchors, margin, what=what)
    a = np.asarray(anchors, dtype=float)
    for p0, p1 in zip(pts[:-1], pts[1:]):
        d = p1 - p0
        s = np.clip(((a - p0) @ d) / max(float(d @ d), 1e-300), 0.0, 1.0)  # closest point to each anchor
        for q in p0 + s[:, None] * d:
            check_workspace(q, anchors, margin, what=f"path segment ({p0[0]:g}, {p0[1]:g}) -> ({p1[0]:g}, {p1[1]:g})")


def dense_path(cfg, per_segment: int = 50):
    """The reference path's vertices and points along its segments, (N, m)."""
    pts = path_points(run_reference(cfg), cfg.scenario.duration, cfg.timing.ts)
    if len(pts) < 2:
        return np.vstack([pts, [cfg.scenario.start]])
    s = np.linspace(0.0, 1.0, per_segment + 1)[:, None]
    along = [p0 + s * (p1 - p0) for p0, p1 in zip(pts[:-1], pts[1:])]
    return np.vstack([*along, [cfg.scenario.start]])
