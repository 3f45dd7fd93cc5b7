"""The fuzzy sliding surface s_F(e, ∫e) of the paper's §2.2.3 (Eq. 25, Table 1, Fig. 5).

The definition is scikit-fuzzy's: `build_system` makes the Antecedents, Consequent and the
49 Rules. `FastSurface` is a vectorised numpy evaluator built from those same skfuzzy
objects (their universes and sampled membership functions) that repeats skfuzzy's
arithmetic: linear interpolation of the sampled input terms, min for AND, max
aggregation, the output universe augmented with each term's cut points, and the exact
centroid of the resulting piecewise-linear curve.
"""

from __future__ import annotations

import functools
import warnings
from dataclasses import dataclass

import numpy as np
from cddr_mj.core.lazy import skfuzzy as fuzz
from cddr_mj.core.lazy import fuzzy_control as ctrl

TERMS: tuple[str, ...] = ("NB", "NM", "NS", "ZE", "PS", "PM", "PB")

# Paper Table 1: rows are the ∫e term, columns the e term, cells the output term.
RULE_TABLE: tuple[tuple[str, ...], ...] = (
    ("NB", "NB", "NB", "NM", "NS", "NS", "ZE"),  # ∫e = NB
    ("NB", "NB", "NM", "NM", "NS", "ZE", "PS"),  # ∫e = NM
    ("NB", "NM", "NM", "NS", "ZE", "PS", "PM"),  # ∫e = NS
    ("NB", "NM", "NS", "ZE", "PS", "PM", "PB"),  # ∫e = ZE
    ("NM", "NS", "ZE", "PS", "PM", "PM", "PB"),  # ∫e = PS
    ("NS", "ZE", "PS", "PM", "PM", "PB", "PB"),  # ∫e = PM
    ("ZE", "PS", "PM", "PM", "PB", "PB", "PB"),  # ∫e = PB
)

INPUT_RANGE = 2.0  # universes of e and ∫e: [-2, 2]
OUTPUT_RANGE = 0.6  # universe of s_F: [-0.6, 0.6]
INPUT_POINTS = 601  # the term vertices (multiples of 2/3) fall on this grid
DEFAULT_OUTPUT_POINTS = 101  # MATLAB's default defuzzification sample count
CHUNK = 2048  # points a call evaluates at once (a surface of 121 x 121 points took 238 MB whole)

# scikit-fuzzy 0.5.0 calls np.maximum(a, b, out) positionally, which numpy 2.4 deprecates.
_SKFUZZY_NP_WARNING = r"Passing more than 2 positional arguments to np\.maximum"


def quiet_skfuzzy():
    warnings.filterwarnings(
        "ignore", message=_SKFUZZY_NP_WARNING, category=DeprecationWarning, module=r"skfuzzy(\..*)?$"
    )


def triangle_vertices(half_range: float, n: int = len(TERMS)) -> list[tuple[float, float, float]]:
    """n symmetric triangles with 50 % overlap whose peaks span [-half_range, half_range]."""
    centres = np.linspace(-half_range, half_range, n)
    h = centres[1] - centres[0]
    return [(float(c - h), float(c), float(c + h)) for c in centres]


def build_variables(output_points: int = DEFAULT_OUTPUT_POINTS):
    """The skfuzzy Antecedents e, ie (∫e) and the Consequent s, with their 7 terms each."""

    e = ctrl.Antecedent(np.linspace(-INPUT_RANGE, INPUT_RANGE, INPUT_POINTS), "e")
    ie = ctrl.Antecedent(np.linspace(-INPUT_RANGE, INPUT_RANGE, INPUT_POINTS), "ie")
    s = ctrl.Consequent(np.linspace(-OUTPUT_RANGE, OUTPUT_RANGE, output_points), "s")
    s.defuzzify_method = "centroid"
    for var, half in ((e, INPUT_RANGE), (ie, INPUT_RANGE), (s, OUTPUT_RANGE)):
        for term, abc in zip(TERMS, triangle_vertices(half)):
            var[term] = fuzz.trimf(var.universe, list(abc))
    return e, ie, s


def build_system(output_points: int = DEFAULT_OUTPUT_POINTS):
    """The 49-rule skfuzzy ControlSystem (min AND, max aggregation, centroid)."""

    e, ie, s = build_variables(output_points)
    rules = [
        ctrl.Rule(ie[TERMS[r]] & e[TERMS[c]], s[out], label=f"ie_{TERMS[r]}_e_{TERMS[c]}")
        for r, row in enumerate(RULE_TABLE)
        for c, out in enumerate(row)
    ]
    return ctrl.ControlSystem(rules)


def _check_finite(e, ie):
    if not (np.all(np.isfinite(e)) and np.all(np.isfinite(ie))):
        raise FloatingPointError(f"fuzzy surface input is not finite: e={e!r}, integral={ie!r}")


class SkfuzzySurface:
    """s_F through skfuzzy's ControlSystemSimulation.compute(): the slow reference."""

    def __init__(self, output_points: int = DEFAULT_OUTPUT_POINTS):

        self.sim = ctrl.ControlSystemSimulation(build_system(output_points), clip_to_bounds=True)

    def __call__(self, e, ie):
        e = np.asarray(e, dtype=float)
        ie = np.asarray(ie, dtype=float)
        _check_finite(e, ie)
        e, ie = np.broadcast_arrays(e, ie)
        out = np.empty(e.shape)
        with warnings.catch_warnings():
            quiet_skfuzzy()
            for idx in np.ndindex(e.shape):
                self.sim.input["e"] = float(e[idx])
                self.sim.input["ie"] = float(ie[idx])
                self.sim.compute()
                out[idx] = self.sim.output["s"]
        return out


@dataclass(frozen=True)
class FastSurface:
    """Vectorised s_F, numerically the same as skfuzzy's compute() (see module doc)."""

    in_universe: np.ndarray  # (M_in,) shared by e and ie
    e_mf: np.ndarray  # (7, M_in) sampled input terms of e
    ie_mf: np.ndarray  # (7, M_in) sampled input terms of ie
    out_universe: np.ndarray  # (M_out,)
    out_mf: np.ndarray  # (7, M_out)
    rule_masks: np.ndarray  # (7 out terms, 7 ie terms, 7 e terms) bool

    @classmethod
    def from_skfuzzy(cls, e, ie, s) -> "FastSurface":
        if not np.array_equal(e.universe, ie.universe):
            raise ValueError("e and ie must share a universe")
        idx = {t: i for i, t in enumerate(TERMS)}
        masks = np.zeros((len(TERMS),) * 3, dtype=bool)
        for r, row in enumerate(RULE_TABLE):
            for c, out in enumerate(row):
                masks[idx[out], r, c] = True
        return cls(
            in_universe=np.asarray(e.universe, dtype=float),
            e_mf=np.array([e[t].mf for t in TERMS], dtype=float),
            ie_mf=np.array([ie[t].mf for t in TERMS], dtype=float),
            out_universe=np.asarray(s.universe, dtype=float),
            out_mf=np.array([s[t].mf for t in TERMS], dtype=float),
            rule_masks=masks,
        )

    def __post_init__(self):
        # Rule cells grouped by output term, for one maximum.reduceat per call.
        masks = self.rule_masks.reshape(len(TERMS), -1)
        order = np.concatenate([np.flatnonzero(m) for m in masks])
        starts = np.cumsum([0] + [int(m.sum()) for m in masks[:-1]])
        with np.errstate(divide="ignore", invalid="ignore"):
            pre = {
                "_rule_order": order,
                "_rule_starts": starts,
                "_e_slope": np.diff(self.e_mf, axis=1) / np.diff(self.in_universe),
                "_ie_slope": np.diff(self.ie_mf, axis=1) / np.diff(self.in_universe),
                "_out_slope": np.diff(self.out_mf, axis=1) / np.diff(self.out_universe),
            }
        for k, v in pre.items():
            object.__setattr__(self, k, v)
        for v in (*pre.values(), self.in_universe, self.e_mf, self.ie_mf, self.out_universe, self.out_mf, self.rule_masks):
            v.setflags(write=False)

    @staticmethod
    def _interp(x, xp, fp, slope):
        """np.interp(x, xp, fp_k) for every row fp_k of fp at once, shape (K,) + x.shape,
        for x within [xp[0], xp[-1]] (numpy's formula: slope * (x - xp[j]) + fp[j])."""
        j = np.minimum(np.searchsorted(xp, x, side="right") - 1, len(xp) - 2)
        return slope[:, j] * (x - xp[j]) + fp[:, j]

    def activations(self, e, ie):
        """Firing level of each output term, shape (N, 7), for flat inputs of shape (N,)."""
        u = self.in_universe
        mu_e = self._interp(np.minimum(np.maximum(e, u[0]), u[-1]), u, self.e_mf, self._e_slope)
        mu_ie = self._interp(np.minimum(np.maximum(ie, u[0]), u[-1]), u, self.ie_mf, self._ie_slope)
        w = np.fmin(mu_ie.T[:, :, None], mu_e.T[:, None, :]).reshape(len(e), -1)  # (N, 49)
        return np.maximum.reduceat(w[:, self._rule_order], self._rule_starts, axis=1)

    def _cut_points(self, cut):
        """skfuzzy's _interp_universe_fast for every term at once: (N, 2*7) points where a
        term's sampled curve crosses its cut level (x[0], a duplicate, where there is none)."""
        x, mf = self.out_universe, self.out_mf
        n = len(x)
        y = cut[:, :, None]  # (N, 7, 1)
        # skfuzzy compares with > for a zero cut and with >= otherwise
        above = np.where(y == 0.0, mf > 0.0, mf >= y)  # (N, 7, n)
        count = above.sum(axis=2)
        first = np.argmax(above, axis=2)
        last = first + count - 1  # the curve is unimodal: its True run is contiguous
        i = np.stack([first - 1, last], axis=-1)  # (N, 7, 2) left index of each crossing
        ok = (count > 0)[..., None] & (i >= 0) & (i <= n - 2)
        i = np.minimum(np.maximum(i, 0), n - 2)
        k = np.arange(len(TERMS))[None, :, None]
        m0 = mf[k, i]
        with np.errstate(divide="ignore", invalid="ignore"):
            xc = x[i] + (cut[..., None] - m0) * (x[i + 1] - x[i]) / (mf[k, i + 1] - m0)
        return np.where(ok, xc, x[0]).reshape(len(cut), -1)

    def __call__(self, e, ie):
        e = np.asarray(e, dtype=float)
        ie = np.asarray(ie, dtype=float)
        _check_finite(e, ie)
        if e.shape != ie.shape:
            e, ie = np.broadcast_arrays(e, ie)
        shape = e.shape
        e, ie = e.ravel(), ie.ravel()
        if len(e) > CHUNK:  # row by row the same numbers; a block's arrays are (CHUNK, 7, M_out)
            return np.concatenate([self._values(e[i : i + CHUNK], ie[i : i + CHUNK])
                                   for i in range(0, len(e), CHUNK)]).reshape(shape)
        return self._values(e, ie).reshape(shape)

    def _values(self, e, ie):
        """s_F at the points (N,) e, ie."""
        cut = self.activations(e, ie)  # (N, 7)
        u = self.out_universe
        x = np.concatenate([np.broadcast_to(u, (len(cut), len(u))), self._cut_points(cut)], axis=1)
        x.sort(axis=1)
        mu = np.minimum(cut.T[:, :, None], self._interp(x, u, self.out_mf, self._out_slope)).max(axis=0)
        return _centroid(x, mu)


def _centroid(x, mu):
    """Row-wise exact centroid of piecewise-linear curves: skfuzzy's trapezoid moments,
    written without its case split (the cases are the same formula; zero-width and
    zero-height segments contribute nothing)."""
    w = np.diff(x, axis=1)
    y1, y2 = mu[:, :-1], mu[:, 1:]
    area = 0.5 * w * (y1 + y2)
    moment_area = (w * w) * (y2 + 0.5 * y1) / 3.0 + x[:, :-1] * area
    return moment_area.sum(axis=1) / np.fmax(area.sum(axis=1), np.finfo(float).eps)


@functools.lru_cache(maxsize=8)
def make_fast_surface(output_points: int = DEFAULT_OUTPUT_POINTS) -> FastSurface:
    """The surface for `output_points` samples of the output universe, built once per
    process (its arrays are read-only, so one object serves every caller)."""
    return FastSurface.from_skfuzzy(*build_variables(output_points))


def make_surface(backend: str = "fast", output_points: int = DEFAULT_OUTPUT_POINTS):
    """s_F by `backend`: "fast" (FastSurface) or "skfuzzy" (its compute(), the slow reference)."""
    if backend == "skfuzzy":
        return SkfuzzySurface(output_points)
    if backend != "fast":
        raise ValueError(f"fuzzy backend must be 'fast' or 'skfuzzy', got {backend!r}")
    return make_fast_surface(output_points)


def saturated(e, ie) -> np.ndarray:
    """True where an input lies beyond the universe and is saturated at its edge."""
    return (np.abs(np.asarray(e)) > INPUT_RANGE) | (np.abs(np.asarray(ie)) > INPUT_RANGE)
