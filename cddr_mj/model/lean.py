"""A model-based law's per-sample dynamics in component form: the wrench of a commanded
acceleration, its closed-form tensions and the drive's compensation (what
`control.model_based` asks at every sample), written once over coordinates that are
Python floats (one run) or numpy arrays with one entry per run (a batch).

numpy's cost on these few numbers is its per-call overhead (a 3 × 4 matmul costs as much as
a hundred float operations), so one run evaluates the formulas on floats; a batch evaluates
the same formulas, in the same order, on arrays. Each operation is IEEE arithmetic or
sqrt, both correctly rounded, and the transcendental functions (sin, cos, tanh) go through
numpy in both, so a run alone and the same run in a batch get the same numbers bitwise
(tested). Against model.dynamics and model.tension the numbers agree to rounding (the sums
and the solve run in another order: a Cholesky solve of W Wᵀ, not its inverse).

It covers robots without caster pulleys whose centre of mass is the platform frame's
origin (`applies`): every library robot. The formulas are those of model.dynamics:
d_i = A_i − p − R b_i, u_i = d_i / |d_i|, W's column i (u_i, (R b_i) × u_i) in the motion's
rows, M = diag(m 1, R I Rᵀ), h = (−m g, ω × (R I Rᵀ) ω), Pott's closed form
t = t_m + Wᵀ (W Wᵀ)⁻¹ (w − W t_m), l̇ = −Wᵀ ẋ and
l̈ = (ḋ·ḋ + d·d̈ − l̇²)/l with ḋ = −(v + ω × R b), d̈ = −(a + α × R b + ω × (ω × R b))."""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np

from cddr_mj.model.robot import WRENCH_ROWS, Robot
from cddr_mj.model.tension import TOL


def applies(geo: Robot) -> bool:
    """Whether the component form covers this robot: no caster pulleys, the centre of mass
    at the platform frame's origin."""
    return not geo.pulleys and not any(geo.com)


class _Floats:
    """One run's coordinates: Python floats."""

    sqrt = staticmethod(math.sqrt)

    @staticmethod
    def cos_sin(x: list) -> tuple[list, list]:  # numpy's, as a batch's (bitwise alike)
        a = np.asarray(x, dtype=float)
        return np.cos(a).tolist(), np.sin(a).tolist()

    @staticmethod
    def tanh(x: list) -> list:
        return np.tanh(np.asarray(x, dtype=float)).tolist()

    @staticmethod
    def where(c, a, b):
        return a if c else b


class _Arrays:
    """A batch's coordinates: arrays (B,)."""

    sqrt = staticmethod(np.sqrt)

    @staticmethod
    def cos_sin(x: list) -> tuple[list, list]:
        return [np.cos(v) for v in x], [np.sin(v) for v in x]

    @staticmethod
    def tanh(x: list) -> list:
        return [np.tanh(v) for v in x]

    where = staticmethod(np.where)


class Law:
    """The constants of one believed robot (its anchors, attachments, inertia, gravity, mass:
    a float, or one per row of a batch) and `tensions`, the law's per-sample call."""

    def __init__(self, geo: Robot):
        self.motion, self.m, self.n = geo.motion, geo.m, geo.n
        self.rows = WRENCH_ROWS[geo.motion]
        self.rigid, self.planar = geo.rigid, geo.planar
        self._ab = [(tuple(float(x) for x in a), tuple(float(x) for x in b)) for a, b in zip(geo.A, geo.B)]
        mass = np.asarray(geo.mass, dtype=float)
        self.mass = float(mass) if mass.ndim == 0 else mass
        self.g = tuple(float(x) for x in geo.gravity)
        self.I = geo.inertia_matrix.tolist()

    # --- the pose's kinematics ---------------------------------------------------------------
    def _rotations(self, ops, poses: list) -> list:
        """Each pose's rotation (rigid platforms): planar (cos θ, sin θ), spatial R's nine
        entries row by row (Rodrigues); the cosines and sines of all poses in one call."""
        if self.motion == "planar_rigid":
            return list(zip(*ops.cos_sin([q[2] for q in poses])))
        ths = [ops.sqrt(q[3] * q[3] + q[4] * q[4] + q[5] * q[5]) for q in poses]
        cs, sn = ops.cos_sin([ops.where(th < 1e-8, 1.0, th) for th in ths])
        out = []
        for q, th, c, s in zip(poses, ths, cs, sn):
            rx, ry, rz = q[3], q[4], q[5]
            t2 = th * th
            small = th < 1e-8
            safe = ops.where(small, 1.0, th)
            a = ops.where(small, 1.0 - t2 / 6, s / safe)
            b = ops.where(small, 0.5 - t2 / 24, (1 - c) / (safe * safe))
            xy, xz, yz = rx * ry, rx * rz, ry * rz
            out.append((1.0 + b * (rx * rx - t2), -a * rz + b * xy, a * ry + b * xz,
                        a * rz + b * xy, 1.0 + b * (ry * ry - t2), -a * rx + b * yz,
                        -a * ry + b * xz, a * rx + b * yz, 1.0 + b * (rz * rz - t2)))
        return out

    def _cables(self, ops, q, R) -> tuple[list, list, list, list]:
        """At pose q (R its rotation, None for a point): R b_i, d_i, l_i and W's columns (a
        planar point mass: the anchors' x and y alone, as model.kinematics has them)."""
        sqrt, motion = ops.sqrt, self.motion
        x, y = q[0], q[1]
        rbs, ds, ls, cols = [], [], [], []
        if motion == "planar_point":
            for (ax, ay, _), _ in self._ab:
                dx, dy = ax - x, ay - y
                ln = sqrt(dx * dx + dy * dy)
                cols.append((dx / ln, dy / ln))
                rbs.append((0.0, 0.0, 0.0))
                ds.append((dx, dy, 0.0))
                ls.append(ln)
        elif motion == "planar_rigid":
            c, s = R
            for (ax, ay, az), (bx, by, bz) in self._ab:
                rx, ry = c * bx - s * by, s * bx + c * by
                dx, dy, dz = ax - x - rx, ay - y - ry, az - bz
                ln = sqrt(dx * dx + dy * dy + dz * dz)
                ux, uy = dx / ln, dy / ln
                cols.append((ux, uy, rx * uy - ry * ux))
                rbs.append((rx, ry, bz))
                ds.append((dx, dy, dz))
                ls.append(ln)
        elif motion == "spatial_point":
            z = q[2]
            for (ax, ay, az), _ in self._ab:
                dx, dy, dz = ax - x, ay - y, az - z
                ln = sqrt(dx * dx + dy * dy + dz * dz)
                cols.append((dx / ln, dy / ln, dz / ln))
                rbs.append((0.0, 0.0, 0.0))
                ds.append((dx, dy, dz))
                ls.append(ln)
        else:
            z = q[2]
            r00, r01, r02, r10, r11, r12, r20, r21, r22 = R
            for (ax, ay, az), (bx, by, bz) in self._ab:
                rx, ry, rz = r00 * bx + r01 * by + r02 * bz, r10 * bx + r11 * by + r12 * bz, r20 * bx + r21 * by + r22 * bz
                dx, dy, dz = ax - x - rx, ay - y - ry, az - z - rz
                ln = sqrt(dx * dx + dy * dy + dz * dz)
                ux, uy, uz = dx / ln, dy / ln, dz / ln
                cols.append((ux, uy, uz, ry * uz - rz * uy, rz * ux - rx * uz, rx * uy - ry * ux))
                rbs.append((rx, ry, rz))
                ds.append((dx, dy, dz))
                ls.append(ln)
        return rbs, ds, ls, cols

    def _split(self, x) -> tuple[tuple, tuple]:
        """A twist (or its rate) as (linear 3, angular 3), zeros where the motion has none."""
        motion = self.motion
        if motion == "planar_point":
            return (x[0], x[1], 0.0), (0.0, 0.0, 0.0)
        if motion == "planar_rigid":
            return (x[0], x[1], 0.0), (0.0, 0.0, x[2])
        if motion == "spatial_point":
            return (x[0], x[1], x[2]), (0.0, 0.0, 0.0)
        return (x[0], x[1], x[2]), (x[3], x[4], x[5])

    def _world_inertia(self, R) -> list:
        """R I Rᵀ (3 × 3) of R's nine entries."""
        I, Rm = self.I, (R[0:3], R[3:6], R[6:9])
        RI = [[r[0] * I[0][j] + r[1] * I[1][j] + r[2] * I[2][j] for j in range(3)] for r in Rm]
        return [[RI[i][0] * Rm[j][0] + RI[i][1] * Rm[j][1] + RI[i][2] * Rm[j][2] for j in range(3)] for i in range(3)]

    def _pose_rate(self, ops, q, v) -> list:
        """d(pose)/dt of the twist v: a rotation vector's rate ṙ = ω − ½ r × ω + c r × (r × ω)."""
        if self.motion != "spatial_rigid":
            return list(v)
        rx, ry, rz = q[3], q[4], q[5]
        wx, wy, wz = v[3], v[4], v[5]
        th = ops.sqrt(rx * rx + ry * ry + rz * rz)
        small = th < 1e-6
        ts = ops.where(small, 1.0, th)
        (c,), (s,) = ops.cos_sin([ts])
        k = ops.where(small, 1.0 / 12, 1 / (ts * ts) - (1 + c) / (2 * ts * s))
        cx, cy, cz = ry * wz - rz * wy, rz * wx - rx * wz, rx * wy - ry * wx
        ccx, ccy, ccz = ry * cz - rz * cy, rz * cx - rx * cz, rx * cy - ry * cx
        return [v[0], v[1], v[2], wx - 0.5 * cx + k * ccx, wy - 0.5 * cy + k * ccy, wz - 0.5 * cz + k * ccz]

    # --- the law ---------------------------------------------------------------------------
    def wrench(self, R, acc, vb) -> list:
        """w = M acc + h(q, vb) (m components)."""
        m, g = self.mass, self.g
        (al, aa), (_, wb) = self._split(acc), self._split(vb)
        lin = [m * al[i] - m * g[i] for i in range(3)]
        ang = [0.0, 0.0, 0.0]
        if self.motion == "planar_rigid":
            ang[2] = self.I[2][2] * aa[2]
        elif self.motion == "spatial_rigid":
            Iw = self._world_inertia(R)
            Ia = [Iw[i][0] * aa[0] + Iw[i][1] * aa[1] + Iw[i][2] * aa[2] for i in range(3)]
            Iv = [Iw[i][0] * wb[0] + Iw[i][1] * wb[1] + Iw[i][2] * wb[2] for i in range(3)]
            ang = [Ia[0] + (wb[1] * Iv[2] - wb[2] * Iv[1]), Ia[1] + (wb[2] * Iv[0] - wb[0] * Iv[2]),
                   Ia[2] + (wb[0] * Iv[1] - wb[1] * Iv[0])]
        full = lin + ang
        return [full[r] for r in self.rows]

    def closed_form(self, ops, cols, w, lo: float, hi: float) -> list:
        """Pott's closed form: t = t_m + Wᵀ λ, (W Wᵀ) λ = w − W t_m (Cholesky), in the
        straight-line code of `closed_form_code` for this robot's m and n."""
        return _closed_form(self.m, self.n)(cols, w, 0.5 * (lo + hi), ops.sqrt)

    def cable_accelerations(self, rbs, ds, ls, v, acc) -> list:
        """l̈_i of the twist v and its rate acc at the pose of (R b_i, d_i, l_i)."""
        out = []
        if self.planar:  # ω and α along z, R b_i in the plane's coordinates: the z terms vanish
            vx, vy, ax, ay = v[0], v[1], acc[0], acc[1]
            wz, alz = (v[2], acc[2]) if self.rigid else (0.0, 0.0)
            w2 = wz * wz
            for (rx, ry, _), (dx, dy, _), ln in zip(rbs, ds, ls):
                ddx, ddy = -(vx - wz * ry), -(vy + wz * rx)
                dddx, dddy = -(ax - alz * ry - w2 * rx), -(ay + alz * rx - w2 * ry)
                ld = (dx * ddx + dy * ddy) / ln
                out.append((ddx * ddx + ddy * ddy + (dx * dddx + dy * dddy) - ld * ld) / ln)
            return out
        (vl, w), (al, alpha) = self._split(v), self._split(acc)
        for rb, d, ln in zip(rbs, ds, ls):
            wrb = (w[1] * rb[2] - w[2] * rb[1], w[2] * rb[0] - w[0] * rb[2], w[0] * rb[1] - w[1] * rb[0])
            arb = (alpha[1] * rb[2] - alpha[2] * rb[1], alpha[2] * rb[0] - alpha[0] * rb[2],
                   alpha[0] * rb[1] - alpha[1] * rb[0])
            wwrb = (w[1] * wrb[2] - w[2] * wrb[1], w[2] * wrb[0] - w[0] * wrb[2], w[0] * wrb[1] - w[1] * wrb[0])
            dd = (-(vl[0] + wrb[0]), -(vl[1] + wrb[1]), -(vl[2] + wrb[2]))
            ddd = (-(al[0] + arb[0] + wwrb[0]), -(al[1] + arb[1] + wwrb[1]), -(al[2] + arb[2] + wwrb[2]))
            ld = (d[0] * dd[0] + d[1] * dd[1] + d[2] * dd[2]) / ln
            out.append((dd[0] * dd[0] + dd[1] * dd[1] + dd[2] * dd[2] + (d[0] * ddd[0] + d[1] * ddd[1] + d[2] * ddd[2])
                        - ld * ld) / ln)
        return out

    def tensions(self, q, v, acc, vd, vb, ts: float, lo: float, hi: float, drive: tuple, band: float,
                 predict: bool, settle) -> np.ndarray:
        """The law's sample: the wrench w = M̂ acc + ĥ(q, vb), its closed-form tensions within
        [lo, hi] with W at the pose half a sample ahead (`predict`: q + ½ ts q̇, else at q),
        `settle(t, ok, arrays)` (the caller's policy where the band cannot hold them: it
        returns the tensions to command; `arrays()` gives W ahead (…, m, n) and w (…, m)),
        then the drive's compensation t − A l̈ − D l̇ − F tanh(l̇_d / band) (drive (A, D, F),
        l̇ = −Wᵀ v and l̇_d = −Wᵀ vd at q). q, v, acc, vd, vb: (m,) for one run, (B, m) for a
        batch; t (n,) or (B, n), ok a bool or (B,)."""
        one = np.ndim(q) == 1
        ops = _Floats if one else _Arrays
        # a batch's columns contiguous, as every array the formulas make (numpy may pick another
        # loop for a strided input, and with it other last bits of a sine or tanh)
        qc, vc, ac, vdc, vbc = ((x.tolist() if one else list(np.ascontiguousarray(x.T))) for x in
                                (np.asarray(a, dtype=float) for a in (q, v, acc, vd, vb)))
        A, D, F = drive
        ahead = qc
        if predict:
            rate = self._pose_rate(ops, qc, vc)
            ahead = [x + 0.5 * ts * r for x, r in zip(qc, rate)]
        here = bool(A or D or F)
        poses = [ahead, qc] if predict and (here or self.motion == "spatial_rigid") else [ahead]
        Rs = self._rotations(ops, poses) if self.rigid else [None] * len(poses)
        geo_a = self._cables(ops, ahead, Rs[0])
        geo_q = (self._cables(ops, qc, Rs[1]) if here else None) if len(poses) > 1 else geo_a
        w = self.wrench(Rs[-1], ac, vbc)  # M̂ and ĥ at q
        cols = geo_a[3]
        t = self.closed_form(ops, cols, w, lo, hi)
        if one:
            ok = all(lo - x <= TOL and x - hi <= TOL for x in t) and all(math.isfinite(x) for x in t)
            t_arr = np.array(t)
        else:
            ok = np.ones(np.shape(qc[0]), dtype=bool)
            for x in t:
                ok &= (lo - x <= TOL) & (x - hi <= TOL) & np.isfinite(x)
            t_arr = np.stack(np.broadcast_arrays(*t), axis=-1)

        def arrays():
            if one:
                return np.array(cols).T, np.array(w)
            W = np.stack([np.stack(np.broadcast_arrays(*c), axis=-1) for c in cols], axis=-1)
            return W, np.stack(np.broadcast_arrays(*w), axis=-1)

        held = settle(t_arr, ok, arrays)
        if not here:
            return held
        if held is not t_arr:
            t = held.tolist() if one else list(held.T)
        rbs, ds, ls, cq = geo_q
        dot = dot_of(self.m)
        if A or D:
            lacc = self.cable_accelerations(rbs, ds, ls, vc, ac)
            t = [x - A * la - D * -dot(col, vc) for x, la, col in zip(t, lacc, cq)]
        if F and band > 0:
            fr = ops.tanh([-dot(col, vdc) / band for col in cq])
            t = [x - F * f for x, f in zip(t, fr)]
        return np.array(t) if one else np.stack(np.broadcast_arrays(*t), axis=-1)


@lru_cache(maxsize=None)
def _closed_form(m: int, n: int):
    space: dict = {}
    exec(closed_form_code(m, n), space)  # noqa: S102  (our own text: the formulas below, unrolled)
    return space["closed_form"]


def closed_form_code(m: int, n: int) -> str:
    """The source of `closed_form(cols, w, tm, sqrt)` for m coordinates and n cables: Pott's
    closed form unrolled into one expression per entry (Python's cost here is per operation
    and per call, not per flop: loops and helper calls cost three times the arithmetic).
    r = w − W t_m 1; W Wᵀ = L Lᵀ (Cholesky, row by row); L y = r; Lᵀ λ = y;
    t_i = t_m + Σ_j W_ji λ_j. Each sum runs in index order."""
    def W(j, i):
        return f"c{i}[{j}]"

    lines = [f"def closed_form(cols, w, tm, sqrt):", f"    {', '.join(f'c{i}' for i in range(n))}, = cols"]
    for j in range(m):
        lines.append(f"    r{j} = w[{j}] - ({' + '.join(W(j, i) for i in range(n))}) * tm")
    for i in range(m):
        for j in range(i + 1):
            g = " + ".join(f"{W(i, k)} * {W(j, k)}" for k in range(n))
            less = "".join(f" - L{i}_{k} * L{j}_{k}" for k in range(j))
            if i == j:
                lines.append(f"    L{i}_{i} = sqrt({g}{less})")
            else:
                lines.append(f"    L{i}_{j} = ({g}{less}) / L{j}_{j}")
    for i in range(m):
        lines.append(f"    y{i} = (r{i}{''.join(f' - L{i}_{k} * y{k}' for k in range(i))}) / L{i}_{i}")
    for i in reversed(range(m)):
        lines.append(f"    l{i} = (y{i}{''.join(f' - L{k}_{i} * l{k}' for k in range(i + 1, m))}) / L{i}_{i}")
    lines.append("    return [" + ", ".join(f"tm + {' + '.join(f'{W(j, i)} * l{j}' for j in range(m))}"
                                      for i in range(n)) + "]")
    return "\n".join(lines) + "\n"


@lru_cache(maxsize=None)
def dot_of(m: int):
    """Σ_j a_j b_j over m entries, unrolled, in index order (not sum(): Python 3.12's float
    sum compensates, an array's would not)."""
    return eval("lambda a, b: " + " + ".join(f"a[{j}] * b[{j}]" for j in range(m)))  # noqa: S307  (our own text)
