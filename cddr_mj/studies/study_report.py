"""A study's report: report.md and its figures from the Parquet table."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from cddr_mj.core.errors import ConfigError
from cddr_mj.core.figstyle import PAGE, pyplot, save_figure
from cddr_mj.core.registry import controllers
from cddr_mj.outputs.tables import markdown_table, poles_findings, poles_markdown
from cddr_mj.analysis.linear import poles_table
from cddr_mj.studies.spec import parse_spec_light
from cddr_mj.studies.draws import sample_config
from cddr_mj.studies.execution import TRANSIENT_S, read_table
from cddr_mj.studies.statistics import BOOTSTRAP, LEVEL, summary, rank_first, p95_finding, PERMUTATIONS, drivers, driver_parameters


def report(study_dir: Path) -> str:

    spec = parse_spec_light(json.loads((study_dir / "spec.json").read_text())["spec"])
    df = read_table(study_dir)
    lab = lambda c: controllers.label(c) if c in controllers else c  # noqa: E731
    head = [f"# Study {spec.name}: {spec.n_samples} samples × {len(spec.scenarios)} scenarios × "
            f"{len(spec.controllers)} controllers × {len(spec.plants)} plants", "",
            f"Rows: {len(df)} ({int((df['status'] == 'ok').sum())} ok, {int((df['status'] == 'failed').sum())} failed, "
            f"{int((df['status'] == 'refused').sum())} refused before simulating). Seed {spec.seed}. "
            f"Uncertain: {', '.join(spec.uncertain) or 'none'}; grid: {', '.join(spec.grid) or 'none'}.", ""]
    if not (df["status"] == "ok").any():  # nothing to summarise: say why, from the rows' own messages
        why = df["message"].value_counts().head(3)
        return "\n".join(head + ["No run completed, so there is no statistic to report. The most frequent reasons:", ""]
                         + [f"- {n} rows: {m}" for m, n in why.items()]) + "\n"
    params = driver_parameters(df)
    s, r, dr = summary(df), rank_first(df), drivers(df, params)
    parts = head + [
             f"## ISE (x + y), max deviation after {TRANSIENT_S:g} s (m), min tension after {TRANSIENT_S:g} s (N): "
             "mean / p5 / p50 / p95", ""]
    def cell(x, m, q):
        v = f"{getattr(x, f'{m}_{q}'):.4g}"
        if m == "ise" and q in ("p50", "p95"):  # with its bootstrap 95 % interval
            v += f" [{getattr(x, f'ise_{q}_lo'):.3g}, {getattr(x, f'ise_{q}_hi'):.3g}]"
        return v

    rows = [[x.scenario, x.plant, lab(x.controller), str(x.runs)]
            + [cell(x, m, q) for m in ("ise", "max_deviation", "tension_min") for q in ("mean", "p5", "p50", "p95")]
            for x in s.itertuples()]
    parts += [markdown_table(["scenario", "plant", "controller", "runs"] + [f"{m} {q}" for m in ("ISE", "max dev", "min T")
                                                                          for q in ("mean", "p5", "p50", "p95")], rows),
              "", f"ISE p50 and p95 with their percentile-bootstrap {LEVEL:.0%} intervals ({BOOTSTRAP} resamples of the "
              "samples); P(first) likewise.", ""]
    parts += ["## Probability of the lowest ISE", ""]
    parts += [markdown_table(["scenario", "plant", "controller", "P(first)", "95 % interval", "samples"],
                             [[x.scenario, x.plant, lab(x.controller), f"{x.p_first:.3f}",
                               f"[{x.p_first_lo:.3f}, {x.p_first_hi:.3f}]", str(x.samples)] for x in r.itertuples()]), ""]
    findings = []
    for (sc, pl), g in s.groupby(["scenario", "plant"]):
        spread = (g["ise_p95"] - g["ise_p5"]) / g["ise_p50"]
        steady = g.loc[spread.idxmin()]
        findings.append(f"- {p95_finding(g, lab)} Relative spread (p95 − p5)/p50: narrowest {lab(steady.controller)} "
                        f"({spread.min():.3f}); each: "
                        + ", ".join(f"{lab(c)} {v:.3f}" for c, v in zip(g["controller"], spread)) + ".")
    parts += ["## What the numbers show", "", *findings, ""]
    if len(dr):
        parts += ["## Which uncertainty drives ISE (Spearman rank correlation of the applied values)", ""]
        top = dr.loc[dr.groupby(["scenario", "plant", "controller"])["spearman_ise"].apply(lambda v: v.abs().idxmax())]
        parts += [markdown_table(["scenario", "plant", "controller", "strongest parameter", "ρ", "p (permutation)"],
                                 [[x.scenario, x.plant, lab(x.controller),
                                   x.parameter if x.p_value < 0.05 else f"{x.parameter} (not significant)",
                                   f"{x.spearman_ise:+.3f}", f"{x.p_value:.3g}"]
                                  for x in top.itertuples()]), ""]
        parts += [f"ρ against ISE x + y, p from {PERMUTATIONS} permutations; a plant without forces is not correlated "
                  "with the mass, the servo or the push, which it does not use.", ""]
        parts += ["All correlations: drivers.csv. Figures: study_ise.png (ECDF of ISE per controller).", ""]
    delays = sorted({int(v) for v in df["applied.delay"].dropna()}) if "applied.delay" in df else [0]
    try:

        poles = poles_table(sample_config(spec, spec.scenarios[0], 0), delays=tuple(delays))
    except (ConfigError, ValueError):
        poles = []
    if poles:
        parts += ["## Linear analysis at the delays the study applied (sampled kinematic plant, nominal gains)", "",
                  poles_markdown(poles), "", *poles_findings(poles), ""]
    s.to_csv(study_dir / "summary.csv", index=False)
    r.to_csv(study_dir / "rank_first.csv", index=False)
    dr.to_csv(study_dir / "drivers.csv", index=False)
    _ecdf_figure(df, study_dir / "study_ise.png")
    return "\n".join(parts) + "\n"


def _ecdf_figure(df, path: Path):

    plt = pyplot()
    ok = df[df["status"] == "ok"]
    groups = sorted(ok.groupby(["scenario", "plant"]).groups)
    if not groups:
        return None
    fig, axes = plt.subplots(1, len(groups), figsize=(PAGE, 2.2), squeeze=False)
    for ax, (sc, pl) in zip(axes[0], groups):
        g = ok[(ok.scenario == sc) & (ok.plant == pl)]
        for c, gc in g.groupby("controller"):
            v = np.sort(gc["ise"].to_numpy())
            col = controllers.color(c)[:3] if c in controllers else None
            ax.step(v, np.arange(1, len(v) + 1) / len(v), where="post", color=col,
                    label=controllers.label(c) if c in controllers else c)
        ax.set_xscale("log")
        ax.set_title(f"{sc}, {pl}")
        ax.set_xlabel("ISE x + y")
    axes[0, 0].set_ylabel("fraction of samples")
    axes[0, 0].legend(loc="lower right")
    return save_figure(fig, path)
