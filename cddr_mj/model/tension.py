"""Tension distribution for n cables on an m-DOF platform (n >= m + 1), pure numpy,
vectorised over poses. The paper's robot: m = 2, n = 4.

W = structure_matrix(anchors, p): (..., 2, 4), column i the unit vector from the effector
toward anchor i (any robot: `robot.Robot.structure_matrix`, (..., m, n)), so the cables exert W·t on the effector. `distribute(W, w, t_min, t_max)`
finds t with W·t = w and t_min <= t <= t_max, where w is the force the cables must exert
(holding a mass m against gravity g: w = -m·g). Methods:

- "closed_form": Pott's closed form, t = t_m + W⁺(w − W·t_m), t_m = (t_min + t_max)/2.
- "improved": the improved closed form (Pott 2009; CASPR id_cf_icfm): while a cable
  violates a bound, fix the worst one at that bound and solve the rest again.
- "qp": reference, minimum ‖t‖₂ within the bounds (scipy SLSQP, one pose at a time).
- "polygon": for n = m + 2 cables, the exact feasible set of Gouttefarde et al. (IEEE T-RO
  2015): t = W⁺w + N·λ with N a basis of W's 2-D null space; the bounds cut the λ plane
  into a convex polygon (empty: infeasible), and the tensions are those of its centroid,
  the point farthest inside on average from every bound.

Where no distribution exists, `nearest` gives the feasible tensions whose wrench is nearest
to the demanded one: min (W t − w)ᵀ M⁻¹ (W t − w) over t_min <= t <= t_max, the wrench error
in the inverse mass metric (M the platform's mass matrix; the identity without one), i.e.
the kinetic-energy norm of the acceleration it leaves unserved, which weighs forces and
moments alike on any platform. Ties (n > m) go to the tensions nearest mid-band.

Sources: Pott, Bruckmann, Mikelsons, "Closed-form force distribution for parallel wire
robots", 2009; CASPR (id_cf_cfm.m, id_cf_icfm.m); Gouttefarde et al., IEEE T-RO 2015.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from cddr_mj.core.errors import ConfigError
from cddr_mj.model.kinematics import unit_gram
from cddr_mj.core.lazy import optimize

METHODS = ("closed_form", "improved", "qp", "polygon")
TOL = 1e-9  # N: a bound counts as held within this


def structure_matrix(anchors, p) -> np.ndarray:
    """(..., 2, 4): column i = unit vector from the effector at p toward anchor i."""
    a = np.asarray(anchors, dtype=float)
    p = np.asarray(p, dtype=float)
    d = a - p[..., None, :]  # (..., 4, 2)
    u = d / np.linalg.norm(d, axis=-1, keepdims=True)
    return np.swapaxes(u, -1, -2)


@dataclass(frozen=True)
class Distribution:
    """Tensions t (..., 4) and, per pose, whether they are feasible; where not, which cable
    breaks which bound and by how much (N; the largest violation)."""

    t: np.ndarray
    feasible: np.ndarray  # (...,) bool
    cable: np.ndarray  # (...,) int, 0-based cable of the worst violation (-1: none)
    bound: np.ndarray  # (...,) str: "t_min", "t_max" or ""
    violation: np.ndarray  # (...,) N, how far the worst cable is beyond its bound (0: none)
    margin: np.ndarray  # (...,) N, min over cables of the distance to the nearer bound (< 0: violated)

    def describe(self, index=()) -> str:
        """One line for pose `index`."""
        if bool(self.feasible[index]):
            return f"feasible, margin {float(self.margin[index]):.3g} N"
        return (f"cable_{int(self.cable[index]) + 1} would need {float(self.t[index][int(self.cable[index])]):.3g} N, "
                f"beyond {self.bound[index]} by {float(self.violation[index]):.3g} N")


def _pinv(W):
    """W⁺ = Wᵀ (W Wᵀ)⁻¹ for W (..., 2, k)."""
    Wt = np.swapaxes(W, -1, -2)
    return Wt @ np.linalg.inv(W @ Wt)


def _assess(t, t_min, t_max) -> Distribution:
    low = t_min - t  # > 0: below t_min
    high = t - t_max
    worst_low, worst_high = low.max(axis=-1), high.max(axis=-1)
    use_high = worst_high > worst_low
    violation = np.maximum(np.where(use_high, worst_high, worst_low), 0.0)
    cable = np.where(use_high, high.argmax(axis=-1), low.argmax(axis=-1))
    feasible = violation <= TOL
    bound = np.where(feasible, "", np.where(use_high, "t_max", "t_min"))
    margin = np.minimum(t - t_min, t_max - t).min(axis=-1)
    return Distribution(t, feasible, np.where(feasible, -1, cable), bound, violation, margin)


@lru_cache(maxsize=64)
def _midpoints(t_min: float, t_max: float, shape: tuple) -> np.ndarray:
    """The band's midpoint broadcast to `shape` (a read-only view: cached, as a sample's law
    asks for the same one each time)."""
    return np.broadcast_to((np.asarray(t_min) + np.asarray(t_max)) / 2.0, shape)


def closed_form(W, w, t_min, t_max) -> np.ndarray:
    """Pott's closed form, shape (..., n)."""
    W = np.asarray(W, dtype=float)
    w = np.asarray(w, dtype=float)
    shape = W.shape[:-2] + (W.shape[-1],)
    if isinstance(t_min, (int, float)) and isinstance(t_max, (int, float)):
        tm = _midpoints(float(t_min), float(t_max), shape)
    else:
        tm = np.broadcast_to((np.asarray(t_min, dtype=float) + np.asarray(t_max, dtype=float)) / 2.0, shape)
    r = w - np.einsum("...ij,...j->...i", W, tm)
    return tm + np.einsum("...ij,...j->...i", _pinv(W), r)


def closed_form_planar_point(anchors, x: float, y: float, wx: float, wy: float, t_min: float,
                             t_max: float) -> tuple[list[float], bool]:
    """`closed_form` for one planar point-mass pose in scalar code (the per-sample tension
    setpoint: numpy's overhead on 2 x n arrays costs more than the arithmetic), with the
    (W Wᵀ)⁻¹ of Pott's W⁺ written out; the tensions and whether they hold [t_min, t_max]
    within TOL. Equal to the array version to rounding (tested)."""
    tm = 0.5 * (t_min + t_max)
    us, a, b, c = unit_gram(anchors, x, y)  # W's columns are −u_i (toward the anchors); W Wᵀ = JᵀJ
    rx, ry = wx, wy
    for ux, uy in us:
        rx += ux * tm
        ry += uy * tm
    det = a * c - b * b
    lx, ly = (c * rx - b * ry) / det, (a * ry - b * rx) / det
    t = [tm - ux * lx - uy * ly for ux, uy in us]
    return t, max(max(t_min - v, v - t_max) for v in t) <= TOL


def held_within(t, t_min, t_max) -> np.ndarray:
    """Whether tensions t (..., n) hold [t_min, t_max] within TOL (the verdict `distribute`
    gives a method's tensions), per pose."""
    return np.maximum(np.maximum.reduce(t_min - t, axis=-1), np.maximum.reduce(t - t_max, axis=-1)) <= TOL


def closed_form_one(W: np.ndarray, w: np.ndarray, t_min: float, t_max: float) -> tuple[np.ndarray, bool]:
    """`closed_form` for one pose (W (m, n)) with scalar bounds, and whether its tensions
    hold [t_min, t_max] within TOL: the per-sample setpoint of any robot, without the
    array form's broadcasting (a quarter of its time). Equal to it to rounding (tested)."""
    tm = 0.5 * (t_min + t_max)
    t = tm + W.T @ np.linalg.solve(W @ W.T, w - tm * W.sum(axis=1))
    return t, held_within(t, t_min, t_max)


NEAREST_TIE = 1e-6  # the mid-band tie-break's weight, relative to the wrench term's largest singular value


def _nearest_one(A, b, lo, hi) -> np.ndarray:
    n = A.shape[1]
    if np.all(hi - lo <= 0):
        return lo.copy()
    eps = NEAREST_TIE * float(np.linalg.norm(A, 2)) + 1e-300
    tm = 0.5 * (lo + hi)
    A_aug = np.vstack([A, eps * np.eye(n)])
    b_aug = np.concatenate([b, eps * tm])
    res = optimize.lsq_linear(A_aug, b_aug, bounds=(lo, hi), method="bvls", tol=1e-12)
    return np.clip(res.x, lo, hi)


def nearest(W, w, t_min, t_max, M=None) -> np.ndarray:
    """The feasible tensions (..., n) whose wrench W t is nearest to w in the inverse mass
    metric of M (..., m, m) (None: the plain Euclidean norm of the wrench): a bounded
    least-squares problem per pose (scipy's BVLS), see the module. Where w can be served
    these are a distribution of it (the one nearest mid-band)."""
    W = np.asarray(W, dtype=float)
    m, n = W.shape[-2:]
    shape = W.shape[:-2]
    Wf = W.reshape((-1, m, n))
    wf = np.broadcast_to(np.asarray(w, dtype=float), shape + (m,)).reshape(-1, m)
    lo = np.broadcast_to(np.asarray(t_min, dtype=float), shape + (n,)).reshape(-1, n)
    hi = np.broadcast_to(np.asarray(t_max, dtype=float), shape + (n,)).reshape(-1, n)
    Mf = None if M is None else np.broadcast_to(np.asarray(M, dtype=float), shape + (m, m)).reshape(-1, m, m)
    out = np.empty((len(Wf), n))
    for i in range(len(Wf)):
        A, b = Wf[i], wf[i]
        if Mf is not None:  # ‖L⁻¹ r‖² = rᵀ M⁻¹ r with M = L Lᵀ
            L = np.linalg.cholesky(Mf[i])
            A, b = np.linalg.solve(L, A), np.linalg.solve(L, b)
        out[i] = _nearest_one(A, b, lo[i], hi[i])
    return out.reshape(shape + (n,))


def _improved_one(W, w, lo, hi) -> np.ndarray:
    free = list(range(W.shape[1]))
    t = np.zeros(W.shape[1])
    rest = w.astype(float).copy()
    while True:
        Wf = W[:, free]
        if len(free) < W.shape[0] or np.linalg.matrix_rank(Wf) < W.shape[0]:
            return np.where(np.isin(np.arange(len(t)), free), np.nan, t)  # no solution left
        tm = (lo[free] + hi[free]) / 2.0
        tf = tm + _pinv(Wf) @ (rest - Wf @ tm)
        below, above = lo[free] - tf, tf - hi[free]
        worst = np.maximum(below, above)
        k = int(np.argmax(worst))
        if worst[k] <= TOL:
            t[free] = tf
            return t
        i = free.pop(k)
        t[i] = lo[i] if below[k] >= above[k] else hi[i]
        rest = rest - W[:, i] * t[i]


def improved(W, w, t_min, t_max) -> np.ndarray:
    """The improved closed form, shape (..., n); NaN where it runs out of cables."""
    W = np.asarray(W, dtype=float)
    shape = W.shape[:-2]
    Wf = W.reshape((-1,) + W.shape[-2:])
    wf = np.broadcast_to(np.asarray(w, dtype=float), shape + (W.shape[-2],)).reshape(-1, W.shape[-2])
    lo = np.broadcast_to(np.asarray(t_min, dtype=float), shape + (W.shape[-1],)).reshape(-1, W.shape[-1])
    hi = np.broadcast_to(np.asarray(t_max, dtype=float), shape + (W.shape[-1],)).reshape(-1, W.shape[-1])
    out = np.array([_improved_one(Wf[i], wf[i], lo[i], hi[i]) for i in range(len(Wf))])
    return out.reshape(shape + (W.shape[-1],))


def min_norm(W, w, t_min, t_max) -> np.ndarray:
    """Reference: minimum ‖t‖₂ subject to W·t = w and the bounds (scipy), shape (..., n)."""

    W = np.asarray(W, dtype=float)
    shape = W.shape[:-2]
    Wf = W.reshape((-1,) + W.shape[-2:])
    m, n = W.shape[-2:]
    wf = np.broadcast_to(np.asarray(w, dtype=float), shape + (m,)).reshape(-1, m)
    lo = np.broadcast_to(np.asarray(t_min, dtype=float), shape + (n,)).reshape(-1, n)
    hi = np.broadcast_to(np.asarray(t_max, dtype=float), shape + (n,)).reshape(-1, n)
    out = np.empty((len(Wf), n))
    for i in range(len(Wf)):
        x0 = np.clip(closed_form(Wf[i], wf[i], lo[i], hi[i]), lo[i], hi[i])
        res = optimize.minimize(lambda t: t @ t, x0, jac=lambda t: 2 * t, method="SLSQP",
                       bounds=list(zip(lo[i], hi[i])),
                       constraints=[{"type": "eq", "fun": lambda t, i=i: Wf[i] @ t - wf[i], "jac": lambda t, i=i: Wf[i]}],
                       options={"ftol": 1e-12, "maxiter": 200})
        # SLSQP may stop on "positive directional derivative" at the optimum: judge the point
        ok = (np.allclose(Wf[i] @ res.x, wf[i], atol=1e-8) and np.all(res.x >= lo[i] - 1e-8)
              and np.all(res.x <= hi[i] + 1e-8))
        out[i] = np.clip(res.x, lo[i], hi[i]) if ok else x0 + np.nan
    return out.reshape(shape + (n,))


def _clip(poly: list, a: np.ndarray, b: float) -> list:
    """The part of the convex polygon (vertices in order) where a·λ <= b (Sutherland-Hodgman)."""
    out = []
    for i, p in enumerate(poly):
        q = poly[(i + 1) % len(poly)]
        fp, fq = a @ p - b, a @ q - b
        if fp <= 0:
            out.append(p)
        if fp * fq < 0:
            out.append(p + (q - p) * (fp / (fp - fq)))
    return out


def _centroid(poly: list) -> np.ndarray:
    P = np.array(poly)
    if len(P) < 3:
        return P.mean(axis=0)
    x, y = P[:, 0], P[:, 1]
    xn, yn = np.roll(x, -1), np.roll(y, -1)
    cross = x * yn - xn * y
    area = cross.sum() / 2
    if abs(area) < 1e-300:
        return P.mean(axis=0)
    return np.array([((x + xn) * cross).sum(), ((y + yn) * cross).sum()]) / (6 * area)


def _polygon_one(W, w, lo, hi) -> np.ndarray:
    m, n = W.shape
    u, sv, vt = np.linalg.svd(W)
    N = vt[m:].T  # (n, 2): W N = 0
    tp = np.linalg.pinv(W) @ w
    big = 10.0 * (float(np.max(np.abs(hi))) + float(np.max(np.abs(tp))) + 1.0)
    poly = [np.array(v, dtype=float) for v in ((-big, -big), (big, -big), (big, big), (-big, big))]
    for i in range(n):
        poly = _clip(poly, N[i], hi[i] - tp[i])  # t_i <= t_max
        if not poly:
            break
        poly = _clip(poly, -N[i], tp[i] - lo[i])  # t_i >= t_min
        if not poly:
            break
    if not poly:
        return np.full(n, np.nan)
    return tp + N @ _centroid(poly)


def polygon(W, w, t_min, t_max) -> np.ndarray:
    """Gouttefarde's polygon method for n = m + 2 cables, shape (..., n); NaN where the
    feasible polygon is empty."""
    W = np.asarray(W, dtype=float)
    m, n = W.shape[-2:]
    if n != m + 2:

        raise ConfigError(f"the polygon method is for n = m + 2 cables; this robot has n = {n}, m = {m}: "
                          "choose closed_form, improved or qp")
    shape = W.shape[:-2]
    Wf = W.reshape((-1, m, n))
    wf = np.broadcast_to(np.asarray(w, dtype=float), shape + (m,)).reshape(-1, m)
    lo = np.broadcast_to(np.asarray(t_min, dtype=float), shape + (n,)).reshape(-1, n)
    hi = np.broadcast_to(np.asarray(t_max, dtype=float), shape + (n,)).reshape(-1, n)
    out = np.array([_polygon_one(Wf[i], wf[i], lo[i], hi[i]) for i in range(len(Wf))])
    return out.reshape(shape + (n,))


def distribute(W, w, t_min, t_max, method: str = "closed_form") -> Distribution:
    """Tensions for wrench w at structure matrices W (see module doc). An ordinary
    infeasible pose is a result (feasible False, with the cable and bound), not an error."""
    if method not in METHODS:

        raise ConfigError(f"tension method must be one of {', '.join(METHODS)}, got {method!r}")
    fn = {"closed_form": closed_form, "improved": improved, "qp": min_norm, "polygon": polygon}[method]
    t = fn(W, w, t_min, t_max)
    lo = np.broadcast_to(np.asarray(t_min, dtype=float), t.shape)
    hi = np.broadcast_to(np.asarray(t_max, dtype=float), t.shape)
    nan = np.isnan(t).any(axis=-1)
    d = _assess(np.where(np.isnan(t), np.inf, t), lo, hi)
    if nan.any():  # a method that found nothing: report the closed form's worst cable instead
        cf = _assess(closed_form(W, w, t_min, t_max), lo, hi)
        pick = lambda a, b: np.where(nan, b, a)  # noqa: E731
        d = Distribution(np.where(nan[..., None], cf.t, t), d.feasible & ~nan, pick(d.cable, cf.cable), pick(d.bound, cf.bound),
                         pick(d.violation, np.maximum(cf.violation, TOL * 2)), pick(d.margin, cf.margin))
    return d
