"""Markdown tables of a run's metrics, shaped like the paper's Tables 4 and 5."""

from __future__ import annotations

from .analysis import AXES, delta_pct

LABELS = {"pi": "PI", "smc": "SMC", "fuzzy_smc": "Fuzzy-SMC"}


def fmt(v, spec: str = ".6f") -> str:
    return "—" if v is None else format(v, spec)


def _table(header: list[str], rows: list[list[str]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(lines)


def deltas(ise: dict[str, float]) -> tuple[float | None, float | None]:
    """The paper's table columns: Δ1 = SMC vs Fuzzy-SMC, Δ2 = PI vs Fuzzy-SMC (Eq. 26-27);
    positive means Fuzzy-SMC has the lower ISE."""
    fz = ise.get("fuzzy_smc")
    d1 = delta_pct(ise["smc"], fz) if fz is not None and "smc" in ise else None
    d2 = delta_pct(ise["pi"], fz) if fz is not None and "pi" in ise else None
    return d1, d2


def ise_table(plant_metrics: dict[str, dict], key: str = "ise") -> str:
    """Rows X and Y, a column per controller, then Δ1 % and Δ2 %."""
    ctrls = list(plant_metrics)
    rows = []
    for a in AXES:
        vals = {c: plant_metrics[c][key][a] for c in ctrls}
        d1, d2 = deltas(vals)
        rows.append([a.upper()] + [fmt(vals[c]) for c in ctrls] + [fmt(d1, ".2f"), fmt(d2, ".2f")])
    return _table([""] + [LABELS[c] for c in ctrls] + ["Δ1 %", "Δ2 %"], rows)


def plants_table(runs: dict[str, dict[str, dict]], comparison: dict[str, dict]) -> str:
    """Per controller: ISE on each plant, and the deviation between the two trajectories."""
    rows = []
    for c, cmp in comparison.items():
        k, p = runs["kinematic"][c], runs["physics"][c]
        rows.append(
            [LABELS[c]]
            + [fmt(k["ise"][a]) for a in AXES]
            + [fmt(p["ise"][a]) for a in AXES]
            + [fmt(cmp["max_deviation"] * 1000, ".3f"), fmt(cmp["rms_deviation"] * 1000, ".3f")]
            + [fmt(p["tension_min"], ".2f") + " … " + fmt(p["tension_max"], ".2f"), fmt(100 * p["slack_fraction"], ".1f")]
        )
    header = [
        "controller", "ISE x kinematic", "ISE y kinematic", "ISE x physics", "ISE y physics",
        "max dev mm", "RMS dev mm", "tension N", "slack %",
    ]
    return _table(header, rows)


def run_report(scenario: str, runs: dict[str, dict[str, dict]], comparison: dict[str, dict]) -> str:
    parts = [f"# {scenario}: ISE by plant and controller", ""]
    for plant, pm in runs.items():
        parts += [f"## {plant} plant: ISE (dense trajectory)", "", ise_table(pm), ""]
        parts += [f"{plant} plant: ISE of the samples (Ts·Σe²)", "", ise_table(pm, "ise_sampled"), ""]
    if comparison:
        parts += ["## kinematic vs physics", "", plants_table(runs, comparison), ""]
    parts += ["Δ1 = SMC vs Fuzzy-SMC, Δ2 = PI vs Fuzzy-SMC, (a − b)/((a + b)/2)·100 (Eq. 26-27)."]
    return "\n".join(parts) + "\n"
