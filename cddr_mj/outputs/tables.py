"""Markdown tables of a run's metrics, shaped like the paper's Tables 4 and 5, the
closed-loop poles' table, and the one Markdown table builder."""

from __future__ import annotations

from cddr_mj.analysis.metrics import AXES, delta_pct
from cddr_mj.core.paperdata import DELTAS
from cddr_mj.core.registry import controllers, is_ideal


def label(c: str) -> str:
    return controllers.label(c) if c in controllers else c


def fmt(v, spec: str | None = None) -> str:
    """A table cell. Default: six decimals, and below 1e-3 four significant digits instead
    (so 2.9e-8 does not print as 0.000000 beside a Δ of −32 %)."""
    if v is None:
        return "—"
    if spec is None:
        return format(v, ".4g") if v != 0 and abs(v) < 1e-3 else format(v, ".6f")
    return format(v, spec)


def markdown_table(header: list[str], rows: list[list[str]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(lines)


def deltas(ise: dict[str, float]) -> tuple[float | None, ...]:
    """The paper's table columns (paperdata.DELTAS): Δ1 = SMC vs Fuzzy-SMC, Δ2 = PI vs
    Fuzzy-SMC (Eq. 26-27); positive means the second has the lower ISE. None where a
    controller of the pair did not run, or both are exactly 0 (a coordinate no controller
    moved: the kinematic plant's z of a planar path)."""
    return tuple(delta_pct(ise[a], ise[b]) if a in ise and b in ise and ise[a] + ise[b] != 0 else None
                 for _, a, b in DELTAS)


def ise_table(plant_metrics: dict[str, dict], key: str = "ise") -> str:
    """Rows X and Y (any robot: a row per coordinate), a column per controller, then Δ1 % and Δ2 %."""
    ctrls = list(plant_metrics)
    rows = []
    for a in (list(plant_metrics[ctrls[0]][key]) if ctrls else AXES):
        vals = {c: plant_metrics[c][key][a] for c in ctrls}
        rows.append([a.upper()] + [fmt(vals[c]) for c in ctrls] + [fmt(d, ".2f") for d in deltas(vals)])
    return markdown_table([""] + [label(c) for c in ctrls] + [name for name, _, _ in DELTAS], rows)


def plants_table(runs: dict[str, dict[str, dict]], ideal: str, other: str, comparison: dict[str, dict]) -> str:
    """Per controller: ISE on each plant, and the deviation between the two trajectories."""
    rows = []
    axes = AXES
    for c, cmp in comparison.items():
        k, p = runs[ideal][c], runs[other][c]
        axes = tuple(k["ise"])
        row = ([label(c)] + [fmt(k["ise"][a]) for a in axes] + [fmt(p["ise"][a]) for a in axes]
               + [fmt(cmp["max_deviation"] * 1000, ".3f"), fmt(cmp["rms_deviation"] * 1000, ".3f")])
        if "tension_min" in p:
            lo, hi = p.get("tension_min_after_1s", p["tension_min"]), p.get("tension_max_after_1s", p["tension_max"])
            row += [fmt(lo, ".2f") + " … " + fmt(hi, ".2f"), fmt(100 * p["slack_fraction"], ".1f")]
        else:
            row += ["—", "—"]
        rows.append(row)
    header = (["controller"] + [f"ISE {a} {ideal}" for a in axes] + [f"ISE {a} {other}" for a in axes]
              + ["max dev mm", "RMS dev mm", "tension N after 1 s", "slack %"])
    return markdown_table(header, rows)


ANGLES = ("theta", "rx", "ry", "rz")  # coordinates in rad: the tables give mrad


def tracking_table(plant_metrics: dict[str, dict]) -> str:
    """As the field reports a run: per controller, RMS error per coordinate (mm, mrad), the
    lead-in (metrics.lead_in: until the error first comes near the path) and the max error
    after it, ISE (summed over the coordinates), the tension range after 1 s, slack %, the
    samples with no tension distribution, the samples with a clipped pull, and the winches' work ∫ Σ|t·l̇| dt."""
    ctrls = list(plant_metrics)
    coords = list(plant_metrics[ctrls[0]]["rms_error"])
    unit = {c: ("mrad" if c in ANGLES else "mm") for c in coords}
    rows = []
    for c in ctrls:
        m = plant_metrics[c]
        row = [label(c)] + [fmt(1000 * m["rms_error"][a], ".4g") for a in coords]
        after = m.get("max_abs_error_after_lead_in")
        row += [fmt(m.get("lead_in_s"), ".3g")]
        row += [fmt(None if after is None else 1000 * after[a], ".4g") for a in coords] + [fmt(sum(m["ise"].values()))]
        if "tension_min" in m:
            lo, hi = m.get("tension_min_after_1s", m["tension_min"]), m.get("tension_max_after_1s", m["tension_max"])
            row += [fmt(lo, ".2f") + " … " + fmt(hi, ".2f"), fmt(100 * m["slack_fraction"], ".2f"),
                    str(m.get("infeasible_samples", 0)), str(m.get("clipped_samples", 0)), fmt(m.get("energy"), ".4g")]
        else:
            row += ["—", "—", "—", "—", "—"]
        rows.append(row)
    header = (["controller"] + [f"RMS {a} {unit[a]}" for a in coords] + ["lead-in s"]
              + [f"max {a} {unit[a]} after lead-in" for a in coords]
              + ["ISE (sum)", "tension N after 1 s", "slack %", "infeasible samples", "clipped samples", "energy J"])
    return markdown_table(header, rows)


def run_report(scenario: str, runs: dict[str, dict[str, dict]], comparisons: dict[tuple[str, str], dict]) -> str:
    parts = [f"# {scenario}: ISE by plant and controller", ""]
    for plant, pm in runs.items():
        parts += [f"## {plant} plant: ISE (dense trajectory)", "", ise_table(pm), ""]
        parts += [f"{plant} plant: ISE of the samples (Ts·Σe²)", "", ise_table(pm, "ise_sampled"), ""]
        if pm and all("rms_error" in m for m in pm.values()):
            parts += [f"{plant} plant: tracking, tensions and energy", "", tracking_table(pm), ""]
    for (ideal, other), cmp in comparisons.items():
        parts += [f"## {ideal} vs {other}", "", plants_table(runs, ideal, other, cmp), ""]
    parts += ["Δ1 = SMC vs Fuzzy-SMC, Δ2 = PI vs Fuzzy-SMC, (a − b)/((a + b)/2)·100 (Eq. 26-27)."]
    return "\n".join(parts) + "\n"


def comparison_key(ideal: str, other: str) -> str:
    """metrics.json's key of a plant comparison: kinematic_vs_physics by default."""
    return f"{ideal}_vs_{other}"


def comparison_pairs(plant_names) -> list[tuple[str, str]]:
    """(ideal plant, other plant) for each non-ideal plant, when the run has an ideal one."""
    ideal = [p for p in plant_names if is_ideal(p)]
    if not ideal:
        return []
    return [(ideal[0], p) for p in plant_names if p != ideal[0]]


def poles_markdown(rows) -> str:
    """The table of linear.Poles rows: gains, largest |z|, the dominant pole."""
    def fmt(v, spec):
        return "—" if v is None else format(v, spec)

    return markdown_table(
        ["controller", "delay (samples)", "Kp (1/s)", "Ki (1/s²)", "largest |z|", "stable", "dominant pole",
         "period s", "time constant s"],
        [[label(r.controller), str(r.delay), f"{r.kp:.4g}", f"{r.ki:.4g}", f"{r.radius:.7f}",
          "yes" if r.radius < 1 else "no", f"{r.dominant.real:.4f} {'+' if r.dominant.imag >= 0 else '−'} "
          f"{abs(r.dominant.imag):.4f}j", fmt(r.period_s, ".3g"), fmt(r.time_constant_s, ".3g")] for r in rows])


def poles_findings(rows) -> list[str]:
    """One sentence per controller, from the table's numbers: up to which delay it is stable."""
    out = []
    for c in dict.fromkeys(r.controller for r in rows):
        mine = sorted((r for r in rows if r.controller == c), key=lambda r: r.delay)
        stable = [r.delay for r in mine if r.radius < 1]
        first_bad = next((r for r in mine if r.radius >= 1), None)
        if first_bad is None:
            out.append(f"- {label(c)}: stable at every delay tabled (largest |z| {max(r.radius for r in mine):.4f}).")
        else:
            ok = f"stable with {max(stable)} sample(s) of delay or fewer" if stable else "unstable even without delay"
            per = f", oscillating with a period of {first_bad.period_s:.3g} s" if first_bad.period_s else ""
            out.append(f"- {label(c)}: {ok}; with {first_bad.delay} the largest |z| is {first_bad.radius:.7f}{per} "
                       "(as a linear loop: saturation and the physics plant's losses may hold it in a bounded cycle).")
    return out
