"""A study's statistics: summaries with bootstrap intervals, rankings, and the parameters that
drive a metric (Spearman with a permutation test)."""

from __future__ import annotations

import numpy as np

from cddr_mj.core.registry import has_forces, plants
from cddr_mj.core.lazy import pandas as pd, stats


BOOTSTRAP = 1000  # resamples of the percentile bootstrap


LEVEL = 0.95


def bootstrap_ci(values, stat, seed=0, resamples: int = BOOTSTRAP, level: float = LEVEL) -> tuple[float, float]:
    """The percentile bootstrap interval of stat(values) (resampling the values with
    replacement, seeded: the same table gives the same interval)."""
    v = np.asarray(values, dtype=float)
    if len(v) < 2:
        return (np.nan, np.nan)
    rng = np.random.default_rng(seed)
    idx = rng.integers(0, len(v), (resamples, len(v)))
    boot = np.array([stat(v[i]) for i in idx])
    a = (1 - level) / 2
    return float(np.quantile(boot, a)), float(np.quantile(boot, 1 - a))


def summary(df):
    """mean / p5 / p50 / p95 of ISE, max deviation and min tension per (scenario, plant,
    controller), with bootstrap 95 % intervals of the ISE's p50 and p95."""
    ok = df[df["status"] == "ok"]
    out = []
    for k, ((sc, pl, c), g) in enumerate(ok.groupby(["scenario", "plant", "controller"], sort=True)):
        row = {"scenario": sc, "plant": pl, "controller": c, "runs": len(g)}
        for m in ("ise", "max_deviation", "tension_min"):
            v = g[m].dropna().to_numpy()
            for name, fn in (("mean", np.mean), ("p5", lambda a: np.percentile(a, 5)), ("p50", np.median),
                             ("p95", lambda a: np.percentile(a, 95))):
                row[f"{m}_{name}"] = float(fn(v)) if len(v) else np.nan
        v = g["ise"].dropna().to_numpy()
        for q in (50, 95):
            row[f"ise_p{q}_lo"], row[f"ise_p{q}_hi"] = bootstrap_ci(v, lambda a, q=q: np.percentile(a, q), seed=[k, q])
        out.append(row)

    return pd.DataFrame(out)


def rank_first(df):
    """P(each controller has the lowest ISE) per (scenario, plant), over the samples."""

    ok = df[df["status"] == "ok"]
    out = []
    for (sc, pl), g in ok.groupby(["scenario", "plant"], sort=True):
        wide = g.pivot_table(index="sample", columns="controller", values="ise")
        wide = wide.dropna()
        best = wide.idxmin(axis=1)
        for j, c in enumerate(wide.columns):
            first = (best == c).to_numpy(dtype=float)
            lo, hi = bootstrap_ci(first, np.mean, seed=[j, len(out)])
            out.append({"scenario": sc, "plant": pl, "controller": c, "p_first": float(np.mean(first)),
                        "p_first_lo": lo, "p_first_hi": hi, "samples": len(wide)})
    return pd.DataFrame(out)


def p95_finding(g, lab) -> str:
    """The lowest-p95 sentence of one (scenario, plant) group, stated only where the best
    controller's interval lies below every other's; otherwise how many samples would settle it
    (the intervals narrow as 1/√n)."""
    g = g.sort_values("ise_p95")
    best, rest = g.iloc[0], g.iloc[1:]
    head = f"{best.scenario}, {best.plant}: "
    if not len(rest):
        return head + f"only {lab(best.controller)} ran."
    runner = rest.iloc[0]
    if np.isfinite(best.ise_p95_hi) and all(best.ise_p95_hi < r.ise_p95_lo for r in rest.itertuples()):
        return (head + f"lowest p95 ISE {lab(best.controller)} ({best.ise_p95:.4g}, 95 % interval "
                f"[{best.ise_p95_lo:.4g}, {best.ise_p95_hi:.4g}]), below every other controller's interval.")
    gap = runner.ise_p95 - best.ise_p95
    width = (best.ise_p95_hi - best.ise_p95_lo) / 2 + (runner.ise_p95_hi - runner.ise_p95_lo) / 2
    if not (np.isfinite(width) and gap > 0):
        need = "more samples"
    else:
        need = f"about {int(np.ceil(best.runs * (width / gap) ** 2))} samples"
    return (head + f"the sample is too small to name the lowest p95 ISE: {lab(best.controller)} {best.ise_p95:.4g} "
            f"[{best.ise_p95_lo:.4g}, {best.ise_p95_hi:.4g}] and {lab(runner.controller)} {runner.ise_p95:.4g} "
            f"[{runner.ise_p95_lo:.4g}, {runner.ise_p95_hi:.4g}] overlap; {need} would settle it.")


PERMUTATIONS = 999


# what a plant without forces (the kinematic one) does not use: it has no mass, servo or pushes
FORCE_PARAMETERS = ("applied.mass", "applied.kv", "push.force", "robot.mass", "robot.kv", "robot.force_limit",
                    "robot.pretension", "robot.t_max")


def spearman_permutation(x, y, permutations: int = PERMUTATIONS, seed: int = 0) -> tuple[float, float]:
    """Spearman's ρ of x and y and its two-sided permutation p-value: (1 + #{|ρ*| >= |ρ|}) /
    (1 + permutations) over `permutations` shuffles of y's ranks (seeded: the same table
    gives the same p)."""

    rx, ry = stats.rankdata(x), stats.rankdata(y)
    rx, ry = rx - rx.mean(), ry - ry.mean()
    den = float(np.sqrt((rx @ rx) * (ry @ ry)))
    if den == 0:
        return float("nan"), 1.0
    rho = float(rx @ ry) / den
    rng = np.random.default_rng(seed)
    perm = np.array([rng.permutation(ry) for _ in range(permutations)])
    null = perm @ rx / den
    return rho, float((1 + np.sum(np.abs(null) >= abs(rho) - 1e-12)) / (1 + permutations))


def uses(plant: str, controller: str, parameter: str, forces: bool) -> bool:
    """Whether a run of this plant and controller uses the parameter: `plant.<name>.*` and
    `controller.<name>.*` only their own part's runs, FORCE_PARAMETERS only plants with forces."""
    kind, _, rest = parameter.partition(".")
    if kind in ("plant", "controller") and "." in rest:
        return rest.split(".", 1)[0] == (plant if kind == "plant" else controller)
    return forces or parameter not in FORCE_PARAMETERS


def drivers(df, params: list[str]):
    """Spearman rank correlation of each parameter's applied value with ISE (x + y) per
    (scenario, plant, controller), with its permutation p-value; a parameter the run does
    not use (`uses`) is left out."""

    ok = df[df["status"] == "ok"]
    out = []
    for (sc, pl, c), g in ok.groupby(["scenario", "plant", "controller"], sort=True):
        forces = has_forces(pl) if pl in plants else True
        for p in params:
            if not uses(pl, c, p, forces):
                continue
            if p in g and g[p].nunique() > 1 and g["ise"].nunique() > 1:
                rho, pv = spearman_permutation(g[p].to_numpy(dtype=float), g["ise"].to_numpy(dtype=float))
                out.append({"scenario": sc, "plant": pl, "controller": c, "parameter": p, "spearman_ise": rho,
                            "p_value": pv, "samples": int(len(g))})
    return pd.DataFrame(out)


def driver_parameters(df) -> list[str]:
    """The columns drivers are taken from: the applied values (the integer delay, not its
    draw; the anchor offsets as their RMS) and the grid's controller and plant fields."""
    skip = {"applied.seed"}
    cols = [c for c in df.columns if c.startswith("applied.") and c not in skip and not c.startswith("applied.anchor_")
            and not c.startswith("applied.push")]
    cols += [c for c in df.columns if c in ("anchor_error_rms", "push.force") or c.startswith(("controller.", "plant."))]
    if not any(c.startswith("applied.") for c in df.columns):  # a table written before the applied values existed
        cols += [c for c in df.columns if c.startswith(("robot.", "scenario."))]
    return cols
