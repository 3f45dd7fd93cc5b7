"""A model-based law's per-sample dynamics in component form: the wrench of a commanded
acceleration, its closed-form tensions and the drive's compensation (what
`control.model_based` asks at every sample), written once over coordinates that are
Python floats (one run) or numpy arrays with one entry per run (a batch).

numpy's cost on these few numbers is its per-call overhead (a 3 × 4 matmul costs as much as
a hundred float operations), so one run evaluates the formulas on floats; a batch evaluates
the same formulas, in the same order, on arrays. The formulas are generated once per motion,
m, n and drive terms as straight-line code (`law_code`), since Python's own cost is per
operation, list and call. Each operation is IEEE arithmetic or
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

    @staticmethod
    def verdict(t: list, lo: float, hi: float) -> bool:
        """Whether every tension is finite and inside [lo, hi] (to TOL)."""
        return all(lo - x <= TOL and x - hi <= TOL for x in t) and all(map(math.isfinite, t))

    stack = staticmethod(np.array)
    unstack = staticmethod(np.ndarray.tolist)

    @staticmethod
    def arrays(cols, w) -> tuple:
        return np.array(cols).T, np.array(w)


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

    @staticmethod
    def verdict(t: list, lo: float, hi: float) -> np.ndarray:
        ok = np.ones(np.shape(t[0]), dtype=bool)
        for x in t:
            ok &= (lo - x <= TOL) & (x - hi <= TOL) & np.isfinite(x)
        return ok

    @staticmethod
    def stack(xs: list) -> np.ndarray:
        return np.stack(np.broadcast_arrays(*xs), axis=-1)

    @staticmethod
    def unstack(x: np.ndarray) -> list:
        return list(x.T)

    @staticmethod
    def arrays(cols, w) -> tuple:
        W = np.stack([np.stack(np.broadcast_arrays(*c), axis=-1) for c in cols], axis=-1)
        return W, np.stack(np.broadcast_arrays(*w), axis=-1)


class Law:
    """The constants of one believed robot (its anchors, attachments, inertia, gravity, mass:
    a float, or one per row of a batch) and `tensions`, the law's per-sample call."""

    def __init__(self, geo: Robot):
        self.motion, self.m, self.n = geo.motion, geo.m, geo.n
        self._laws: dict = {}  # law_code's function by its terms (predict, here, ad, friction)
        mass = np.asarray(geo.mass, dtype=float)
        self.mass = float(mass) if mass.ndim == 0 else mass
        # law_code's constants: each cable's anchor and attachment, gravity, the inertia's entries
        self.constants = (tuple(float(x) for a, b in zip(geo.A, geo.B) for x in (*a, *b))
                          + tuple(float(x) for x in geo.gravity) + tuple(geo.inertia_matrix.ravel().tolist()))

    def tensions(self, q, v, acc, vd, vb, ts: float, lo: float, hi: float, drive: tuple, band: float,
                 predict: bool, settle) -> np.ndarray:
        """The law's sample: the wrench w = M̂ acc + ĥ(q, vb), its closed-form tensions within
        [lo, hi] with W at the pose half a sample ahead (`predict`: q + ½ ts q̇, else at q),
        `settle(t, ok, arrays)` (the caller's policy where the band cannot hold them: it
        returns the tensions to command; `arrays()` gives W ahead (…, m, n) and w (…, m)),
        then the drive's compensation t − A l̈ − D l̇ − F tanh(l̇_d / band) (drive (A, D, F),
        l̇ = −Wᵀ v and l̇_d = −Wᵀ vd at q). q, v, acc, vd, vb: (m,) for one run, (B, m) for a
        batch; t (n,) or (B, n), ok a bool or (B,). The formulas are `law_code`'s, made once
        for the robot's motion, m, n and which terms the call has."""
        q = np.asarray(q, dtype=float)
        one = q.ndim == 1
        ops = _Floats if one else _Arrays
        A, D, F = drive
        key = (bool(predict), bool(A or D or F), bool(A or D), bool(F and band > 0))
        law = self._laws.get(key)
        if law is None:
            law = self._laws[key] = _law(self.motion, self.m, self.n, *key)
        if one:
            args = [x.tolist() for x in (q, *(np.asarray(a, dtype=float) for a in (v, acc, vd, vb)))]
        else:  # a batch's columns contiguous, as every array the formulas make (numpy may pick another
            # loop for a strided input, and with it other last bits of a sine or tanh)
            args = [list(np.ascontiguousarray(np.asarray(x, dtype=float).T)) for x in (q, v, acc, vd, vb)]
        return law(*args, ts, lo, hi, A, D, F, band, self.mass, self.constants, ops, settle)


@lru_cache(maxsize=None)
def _law(motion: str, m: int, n: int, predict: bool, here: bool, ad: bool, friction: bool):
    space: dict = {}
    exec(law_code(motion, m, n, predict, here, ad, friction), space)  # noqa: S102  (our own text: law_code's)
    return space["law"]


def law_code(motion: str, m: int, n: int, predict: bool, here: bool, ad: bool, friction: bool) -> str:
    """The source of `law(q, v, acc, vd, vb, ts, lo, hi, A, D, F, band, mass, K, ops, settle)`,
    the law's sample for one motion, m coordinates and n cables: straight-line code, one
    line per quantity (Python's cost here is per operation and per call: loops, lists and
    helper calls cost more than the arithmetic). `predict`: W at the pose half a sample
    ahead; `here`: a drive to compensate (`ad`: its inertia or damping; `friction`: its dry
    friction with a band). The same formulas, in the same order, on floats or on arrays (ops).
    Each sum runs in index order."""
    rigid, planar = motion in ("planar_rigid", "spatial_rigid"), motion.startswith("planar")
    L = []

    def put(line: str) -> None:
        L.append("    " + line)

    names = ", ".join
    put(f"{names(f'q{j}' for j in range(m))}, = q")
    for arg in ("v", "acc", "vd", "vb"):
        put(f"{names(f'{arg}{j}' for j in range(m))}, = {arg}")
    K = [f"{c}{i}" for i in range(n) for c in ("ax", "ay", "az", "bx", "by", "bz")]
    put(f"{names(K + ['g0', 'g1', 'g2'] + [f'I{i}{j}' for i in range(3) for j in range(3)])}, = K")
    put("sqrt, where, cos_sin = ops.sqrt, ops.where, ops.cos_sin")

    def split(x: str) -> tuple[tuple, tuple]:  # a twist (or its rate): (linear 3, angular 3), zeros where none
        if motion == "planar_point":
            return (f"{x}0", f"{x}1", "0.0"), ("0.0", "0.0", "0.0")
        if motion == "planar_rigid":
            return (f"{x}0", f"{x}1", "0.0"), ("0.0", "0.0", f"{x}2")
        if motion == "spatial_point":
            return (f"{x}0", f"{x}1", f"{x}2"), ("0.0", "0.0", "0.0")
        return (f"{x}0", f"{x}1", f"{x}2"), (f"{x}3", f"{x}4", f"{x}5")

    # the pose ahead, h = q + ½ ts q̇ (a rotation vector's rate ṙ = ω − ½ r × ω + c r × (r × ω))
    poses = ["q"]
    if predict:
        rate = [f"v{j}" for j in range(m)]
        if motion == "spatial_rigid":
            put("pth = sqrt(q3 * q3 + q4 * q4 + q5 * q5)")
            put("psmall = pth < 1e-6")
            put("pts = where(psmall, 1.0, pth)")
            put("(pc,), (ps,) = cos_sin([pts])")
            put("pk = where(psmall, 1.0 / 12, 1 / (pts * pts) - (1 + pc) / (2 * pts * ps))")
            put("pcx, pcy, pcz = q4 * v5 - q5 * v4, q5 * v3 - q3 * v5, q3 * v4 - q4 * v3")
            put("pccx, pccy, pccz = q4 * pcz - q5 * pcy, q5 * pcx - q3 * pcz, q3 * pcy - q4 * pcx")
            rate[3:] = ["v3 - 0.5 * pcx + pk * pccx", "v4 - 0.5 * pcy + pk * pccy", "v5 - 0.5 * pcz + pk * pccz"]
        for j in range(m):
            put(f"h{j} = q{j} + 0.5 * ts * ({rate[j]})" if " " in rate[j] else f"h{j} = q{j} + 0.5 * ts * {rate[j]}")
        poses = ["h", "q"] if (here or motion == "spatial_rigid") else ["h"]
    ahead, at_q = poses[0], poses[-1]  # W's pose; M̂ and ĥ's (and the drive's) pose

    # each pose's rotation: planar (cos θ, sin θ), spatial R's nine entries row by row (Rodrigues)
    if motion == "planar_rigid":
        put(f"({names(f'c{P}' for P in poses)},), ({names(f's{P}' for P in poses)},) = "
            f"cos_sin([{names(f'{P}2' for P in poses)}])")
    elif motion == "spatial_rigid":
        for P in poses:
            put(f"th{P} = sqrt({P}3 * {P}3 + {P}4 * {P}4 + {P}5 * {P}5)")
        put(f"({names(f'c{P}' for P in poses)},), ({names(f's{P}' for P in poses)},) = "
            f"cos_sin([{names(f'where(th{P} < 1e-8, 1.0, th{P})' for P in poses)}])")
        for P in poses:
            put(f"t2{P} = th{P} * th{P}")
            put(f"small{P} = th{P} < 1e-8")
            put(f"safe{P} = where(small{P}, 1.0, th{P})")
            put(f"a{P} = where(small{P}, 1.0 - t2{P} / 6, s{P} / safe{P})")
            put(f"b{P} = where(small{P}, 0.5 - t2{P} / 24, (1 - c{P}) / (safe{P} * safe{P}))")
            x, y, z = f"{P}3", f"{P}4", f"{P}5"
            put(f"xy{P}, xz{P}, yz{P} = {x} * {y}, {x} * {z}, {y} * {z}")
            a, b = f"a{P}", f"b{P}"
            put(f"R{P}0, R{P}1, R{P}2 = 1.0 + {b} * ({x} * {x} - t2{P}), -{a} * {z} + {b} * xy{P}, "
                f"{a} * {y} + {b} * xz{P}")
            put(f"R{P}3, R{P}4, R{P}5 = {a} * {z} + {b} * xy{P}, 1.0 + {b} * ({y} * {y} - t2{P}), "
                f"-{a} * {x} + {b} * yz{P}")
            put(f"R{P}6, R{P}7, R{P}8 = -{a} * {y} + {b} * xz{P}, {a} * {x} + {b} * yz{P}, "
                f"1.0 + {b} * ({z} * {z} - t2{P})")

    # the cables at a pose: R b_i, d_i = A_i − p − R b_i, l_i, W's column (u_i, (R b_i) × u_i);
    # a planar point mass: the anchors' x and y alone, as model.kinematics has them
    def cables(P: str) -> None:
        for i in range(n):
            ax, ay, az, bx, by, bz = (f"{c}{i}" for c in ("ax", "ay", "az", "bx", "by", "bz"))
            rb, d, ln, u = f"rb{P}{i}_", f"d{P}{i}_", f"l{P}{i}", f"u{P}{i}_"
            if motion == "planar_point":
                put(f"{d}0, {d}1, {d}2 = {ax} - {P}0, {ay} - {P}1, 0.0")
                put(f"{ln} = sqrt({d}0 * {d}0 + {d}1 * {d}1)")
                put(f"{u}0, {u}1 = {d}0 / {ln}, {d}1 / {ln}")
                put(f"{rb}0 = {rb}1 = {rb}2 = 0.0")
            elif motion == "planar_rigid":
                put(f"{rb}0, {rb}1, {rb}2 = c{P} * {bx} - s{P} * {by}, s{P} * {bx} + c{P} * {by}, {bz}")
                put(f"{d}0, {d}1, {d}2 = {ax} - {P}0 - {rb}0, {ay} - {P}1 - {rb}1, {az} - {bz}")
                put(f"{ln} = sqrt({d}0 * {d}0 + {d}1 * {d}1 + {d}2 * {d}2)")
                put(f"{u}0, {u}1 = {d}0 / {ln}, {d}1 / {ln}")
                put(f"{u}2 = {rb}0 * {u}1 - {rb}1 * {u}0")
            elif motion == "spatial_point":
                put(f"{d}0, {d}1, {d}2 = {ax} - {P}0, {ay} - {P}1, {az} - {P}2")
                put(f"{ln} = sqrt({d}0 * {d}0 + {d}1 * {d}1 + {d}2 * {d}2)")
                put(f"{u}0, {u}1, {u}2 = {d}0 / {ln}, {d}1 / {ln}, {d}2 / {ln}")
                put(f"{rb}0 = {rb}1 = {rb}2 = 0.0")
            else:
                put(f"{rb}0 = R{P}0 * {bx} + R{P}1 * {by} + R{P}2 * {bz}")
                put(f"{rb}1 = R{P}3 * {bx} + R{P}4 * {by} + R{P}5 * {bz}")
                put(f"{rb}2 = R{P}6 * {bx} + R{P}7 * {by} + R{P}8 * {bz}")
                put(f"{d}0, {d}1, {d}2 = {ax} - {P}0 - {rb}0, {ay} - {P}1 - {rb}1, {az} - {P}2 - {rb}2")
                put(f"{ln} = sqrt({d}0 * {d}0 + {d}1 * {d}1 + {d}2 * {d}2)")
                put(f"{u}0, {u}1, {u}2 = {d}0 / {ln}, {d}1 / {ln}, {d}2 / {ln}")
                put(f"{u}3, {u}4, {u}5 = {rb}1 * {u}2 - {rb}2 * {u}1, {rb}2 * {u}0 - {rb}0 * {u}2, "
                    f"{rb}0 * {u}1 - {rb}1 * {u}0")

    cables(ahead)
    if here and at_q != ahead:
        cables(at_q)

    # w = M̂ acc + ĥ(q, vb): (m acc − m g, R I Rᵀ α + ω × (R I Rᵀ) ω) in the motion's rows
    (al, aa), (_, wb) = split("acc"), split("vb")
    full = [f"mass * {al[i]} - mass * g{i}" for i in range(3)] + ["0.0", "0.0", "0.0"]
    if motion == "planar_rigid":
        full[5] = f"I22 * {aa[2]}"
    elif motion == "spatial_rigid":
        P = at_q
        for i in range(3):
            for j in range(3):
                put(f"RI{i}{j} = R{P}{3 * i} * I0{j} + R{P}{3 * i + 1} * I1{j} + R{P}{3 * i + 2} * I2{j}")
        for i in range(3):
            for j in range(3):
                put(f"Iw{i}{j} = RI{i}0 * R{P}{3 * j} + RI{i}1 * R{P}{3 * j + 1} + RI{i}2 * R{P}{3 * j + 2}")
        for i in range(3):
            put(f"Ia{i} = Iw{i}0 * {aa[0]} + Iw{i}1 * {aa[1]} + Iw{i}2 * {aa[2]}")
            put(f"Iv{i} = Iw{i}0 * {wb[0]} + Iw{i}1 * {wb[1]} + Iw{i}2 * {wb[2]}")
        full[3:] = [f"Ia0 + ({wb[1]} * Iv2 - {wb[2]} * Iv1)", f"Ia1 + ({wb[2]} * Iv0 - {wb[0]} * Iv2)",
                    f"Ia2 + ({wb[0]} * Iv1 - {wb[1]} * Iv0)"]
    for j, r in enumerate(WRENCH_ROWS[motion]):
        put(f"w{j} = {full[r]}")

    # Pott's closed form with W ahead, the verdict, the caller's policy
    put("tm = 0.5 * (lo + hi)")
    L.extend("    " + line for line in _closed_form_lines(m, n, lambda j, i: f"u{ahead}{i}_{j}", lambda j: f"w{j}"))
    ts_ = [f"t{i}" for i in range(n)]
    put(f"ok = ops.verdict([{names(ts_)}], lo, hi)")
    put(f"t_arr = ops.stack([{names(ts_)}])")
    cols = names(f"({names(f'u{ahead}{i}_{j}' for j in range(m))},)" for i in range(n))
    put(f"held = settle(t_arr, ok, lambda: ops.arrays(({cols},), ({names(f'w{j}' for j in range(m))},)))")
    if not here:
        put("return held")
        return "def law(q, v, acc, vd, vb, ts, lo, hi, A, D, F, band, mass, K, ops, settle):\n" + "\n".join(L) + "\n"
    put("if held is not t_arr:")
    put(f"    {names(ts_)}, = ops.unstack(held)")

    # the drive's compensation at q: t − A l̈ − D l̇ − F tanh(l̇_d / band), l̇ = −Wᵀ v, l̇_d = −Wᵀ vd;
    # l̈ = (ḋ·ḋ + d·d̈ − l̇²)/l with ḋ = −(v + ω × R b), d̈ = −(a + α × R b + ω × (ω × R b))
    P = at_q

    def dot(i: int, x: str) -> str:
        return " + ".join(f"u{P}{i}_{j} * {x}{j}" for j in range(m))

    if ad:
        for i in range(n):
            rb, d, ln = f"rb{P}{i}_", f"d{P}{i}_", f"l{P}{i}"
            if planar:  # ω and α along z, R b_i in the plane's coordinates: the z terms vanish
                wz, alz = ("v2", "acc2") if rigid else ("0.0", "0.0")
                put(f"ddx, ddy = -(v0 - {wz} * {rb}1), -(v1 + {wz} * {rb}0)")
                put(f"dddx = -(acc0 - {alz} * {rb}1 - {wz} * {wz} * {rb}0)" if rigid else
                    f"dddx = -(acc0 - {alz} * {rb}1 - 0.0 * {rb}0)")
                put(f"dddy = -(acc1 + {alz} * {rb}0 - {wz} * {wz} * {rb}1)" if rigid else
                    f"dddy = -(acc1 + {alz} * {rb}0 - 0.0 * {rb}1)")
                put(f"ld = ({d}0 * ddx + {d}1 * ddy) / {ln}")
                put(f"la = (ddx * ddx + ddy * ddy + ({d}0 * dddx + {d}1 * dddy) - ld * ld) / {ln}")
            else:
                (vl, w), (a_, al_) = split("v"), split("acc")
                put(f"wrb0, wrb1, wrb2 = {w[1]} * {rb}2 - {w[2]} * {rb}1, {w[2]} * {rb}0 - {w[0]} * {rb}2, "
                    f"{w[0]} * {rb}1 - {w[1]} * {rb}0")
                put(f"arb0, arb1, arb2 = {al_[1]} * {rb}2 - {al_[2]} * {rb}1, {al_[2]} * {rb}0 - {al_[0]} * {rb}2, "
                    f"{al_[0]} * {rb}1 - {al_[1]} * {rb}0")
                put(f"wwrb0, wwrb1, wwrb2 = {w[1]} * wrb2 - {w[2]} * wrb1, {w[2]} * wrb0 - {w[0]} * wrb2, "
                    f"{w[0]} * wrb1 - {w[1]} * wrb0")
                put(f"dd0, dd1, dd2 = -({vl[0]} + wrb0), -({vl[1]} + wrb1), -({vl[2]} + wrb2)")
                put(f"ddd0, ddd1, ddd2 = -({a_[0]} + arb0 + wwrb0), -({a_[1]} + arb1 + wwrb1), "
                    f"-({a_[2]} + arb2 + wwrb2)")
                put(f"ld = ({d}0 * dd0 + {d}1 * dd1 + {d}2 * dd2) / {ln}")
                put(f"la = (dd0 * dd0 + dd1 * dd1 + dd2 * dd2 + ({d}0 * ddd0 + {d}1 * ddd1 + {d}2 * ddd2) "
                    f"- ld * ld) / {ln}")
            put(f"t{i} = t{i} - A * la - D * -({dot(i, 'v')})")
    if friction:
        rates = names(f"-({dot(i, 'vd')}) / band" for i in range(n))
        put(f"{names(f'f{i}' for i in range(n))}, = ops.tanh([{rates}])")
        for i in range(n):
            put(f"t{i} = t{i} - F * f{i}")
    put(f"return ops.stack([{names(ts_)}])")
    return "def law(q, v, acc, vd, vb, ts, lo, hi, A, D, F, band, mass, K, ops, settle):\n" + "\n".join(L) + "\n"


def _closed_form_lines(m: int, n: int, W, w) -> list[str]:
    """Pott's closed form as straight-line code: the tensions t0 … t(n−1) of W's entries
    W(j, i) (row j, cable i) and the wrench's w(j), with tm and sqrt in scope.
    r = w − W t_m 1; W Wᵀ = L Lᵀ (Cholesky, row by row); L y = r; Lᵀ λ = y;
    t_i = t_m + Σ_j W_ji λ_j. Each sum runs in index order."""
    lines = []
    for j in range(m):
        lines.append(f"r{j} = {w(j)} - ({' + '.join(W(j, i) for i in range(n))}) * tm")
    for i in range(m):
        for j in range(i + 1):
            g = " + ".join(f"{W(i, k)} * {W(j, k)}" for k in range(n))
            less = "".join(f" - L{i}_{k} * L{j}_{k}" for k in range(j))
            if i == j:
                lines.append(f"L{i}_{i} = sqrt({g}{less})")
            else:
                lines.append(f"L{i}_{j} = ({g}{less}) / L{j}_{j}")
    for i in range(m):
        lines.append(f"y{i} = (r{i}{''.join(f' - L{i}_{k} * y{k}' for k in range(i))}) / L{i}_{i}")
    for i in reversed(range(m)):
        lines.append(f"l{i} = (y{i}{''.join(f' - L{k}_{i} * l{k}' for k in range(i + 1, m))}) / L{i}_{i}")
    for i in range(n):
        lines.append(f"t{i} = tm + {' + '.join(f'{W(j, i)} * l{j}' for j in range(m))}")
    return lines
