"""`python -m cddr_mj.run paper`: the paper's two tests with its three controllers on both
plants, our Tables 4 and 5 beside the paper's, the ranking verdict, an assumption study,
gain tuning, and the kinematic-vs-physics study with a servo-gain and mass sweep."""

from __future__ import annotations

import numpy as np
import sys
import dataclasses
import os
from pathlib import Path

from cddr_mj.analysis.metrics import AXES, delta_pct, compare_plants, metrics
from cddr_mj.pipeline.api import config as build_config
from cddr_mj.model.config import RobotConfig, RunConfig
from cddr_mj.core.paperdata import PAPER_CONTROLLERS, PAPER_DELTA, PAPER_ISE, PAPER_RANKING, PAPER_TESTS
from cddr_mj.outputs.tables import fmt, label, markdown_table, poles_findings, poles_markdown
from cddr_mj.control.controllers import TABLE3
from cddr_mj.core.errors import ConfigError
from cddr_mj.pipeline.experiment import run_all, versions, write_results
from cddr_mj.core.figstyle import PAGE, pyplot, save_figure
from cddr_mj.control.fuzzy import INPUT_RANGE, RULE_TABLE, TERMS, make_fast_surface
from cddr_mj.core.registry import controllers
from cddr_mj.core.rundir import check_writable, run_directory, utc_stamp
from cddr_mj.sim.simulation import SimulationError, simulate, simulate_continuous
from cddr_mj.studies.tune import default_executor, landscape_figure, tune
from cddr_mj.core import flags
from cddr_mj.outputs.html import write_index
from cddr_mj.analysis.linear import poles_table
from cddr_mj.outputs.plots import write_figures

CONTROLLERS = PAPER_CONTROLLERS
TESTS = PAPER_TESTS
KV_SWEEP = (25.0, 50.0, 100.0, 200.0, 500.0, 1000.0)
MASS_SWEEP = (0.02, 0.1, 0.5)
MATCH = 1e-3  # a reproduction search "matches" when sum(log(ISE/paper)^2) is below this (about 2 % per axis)


def _metrics_of(args) -> dict:
    """One run, by config dict, controller and mode ("sampled" or "continuous"); returns its
    metrics (picklable)."""

    cfg_dict, controller, mode = args
    cfg = RunConfig.from_dict(cfg_dict)
    try:
        tr = simulate_continuous(cfg, controller) if mode == "continuous" else simulate(cfg, controller, "kinematic")
    except SimulationError as exc:
        return {"failed": str(exc)}
    return metrics(tr)


def _deviation_of(args) -> dict:

    cfg_dict, controller = args
    cfg = RunConfig.from_dict(cfg_dict)
    k, p = simulate(cfg, controller, "kinematic"), simulate(cfg, controller, "physics")
    m = metrics(p)
    return {"ise_physics": m["ise"], "ise_kinematic": metrics(k)["ise"],
            "slack_fraction": m["slack_fraction"], "tension_max": m["tension_max"],
            "physics_step": cfg.physics.physics_step, **compare_plants(k, p)}


def base_config(kind: str, duration: float | None = None, controllers: tuple[str, ...] = CONTROLLERS,
                plants: tuple[str, ...] = ("kinematic", "physics")) -> RunConfig:
    kw = {} if duration is None else {"duration": duration}
    return build_config(kind, controllers=controllers, plants=plants, video=False, **kw)


def variants(kind: str, duration: float | None) -> list[tuple[str, RunConfig, tuple[str, ...], str]]:
    """(label, config, controllers, mode) of the assumption study, all on the kinematic model."""
    b = base_config(kind, duration)
    fz = b.params_of("fuzzy_smc")
    return [
        (f"baseline: Ts {b.timing.ts:g} s, {b.params_of('pi').integral_rule}-Euler ∫e, {b.params_of('smc').switch}, "
         f"{fz.output_points} points", b, CONTROLLERS, "sampled"),
        ("continuous control (no sampling)", b, CONTROLLERS, "continuous"),
        ("∫e by backward Euler", b.with_all_params(integral_rule="backward"), CONTROLLERS, "sampled"),
        ("∫e by trapezoid", b.with_all_params(integral_rule="trapezoid"), CONTROLLERS, "sampled"),
        ("SMC with sign(σ) (Eq. 17)", b.replace_params("smc", switch="sign"), ("smc",), "sampled"),
        ("Fuzzy-SMC law: s_F directly", b.replace_params("fuzzy_smc", law="direct"), ("fuzzy_smc",), "sampled"),
        ("fuzzy output universe: 21 points", b.replace_params("fuzzy_smc", output_points=21), ("fuzzy_smc",), "sampled"),
        ("fuzzy output universe: 1001 points", b.replace_params("fuzzy_smc", output_points=1001), ("fuzzy_smc",), "sampled"),
    ]


def ranking(ise: dict[str, float]) -> tuple[str, ...]:
    return tuple(sorted(ise, key=ise.get))


def _rank_text(r) -> str:
    return " < ".join(label(c) for c in r)


def tables_side_by_side(kind: str, runs: dict) -> str:
    """Rows: the paper's printed values, Δ recomputed from them, and ours on each plant."""
    p = PAPER_ISE[kind]
    d1p, d2p = PAPER_DELTA[kind]
    header = ["source", "axis", *[label(c) for c in CONTROLLERS], "Δ1 %", "Δ2 %"]
    rows = [["paper, as printed", "X, Y", *[fmt(p[c], ".4f") for c in CONTROLLERS], fmt(d1p, ".2f"), fmt(d2p, ".2f")],
            ["paper, Δ recomputed from its ISE", "X, Y", "", "", "",
             fmt(delta_pct(p["smc"], p["fuzzy_smc"]), ".2f"), fmt(delta_pct(p["pi"], p["fuzzy_smc"]), ".2f")]]
    for plant, key, lbl in (("kinematic", "ise", "ours, kinematic, ∫e² dt"),
                            ("kinematic", "ise_sampled", "ours, kinematic, Ts·Σe²"),
                            ("physics", "ise", "ours, physics, ∫e² dt")):
        for a in AXES:
            v = {c: runs[plant][c][key][a] for c in CONTROLLERS}
            rows.append([lbl, a.upper()] + [fmt(v[c]) for c in CONTROLLERS]
                        + [fmt(delta_pct(v["smc"], v["fuzzy_smc"]), ".2f"), fmt(delta_pct(v["pi"], v["fuzzy_smc"]), ".2f")])
    return markdown_table(header, rows)


def verdict(runs_by_test: dict) -> list[str]:
    out = []
    for kind, runs in runs_by_test.items():
        for plant in ("kinematic", "physics"):
            for a in AXES:
                r = ranking({c: runs[plant][c]["ise"][a] for c in CONTROLLERS})
                holds = "holds" if r == PAPER_RANKING else "does NOT hold"
                out.append(f"- {kind}, {plant} plant, {a.upper()}: {_rank_text(r)} — the paper's ranking "
                           f"({_rank_text(PAPER_RANKING)}) {holds}.")
    return out


def assumption_table(results: dict) -> str:
    header = ["variant"] + [f"{kind} {label(c)}" for kind in TESTS for c in CONTROLLERS] + ["step ranking", "square ranking"]
    rows = []
    for lbl in results[TESTS[0]]:
        row, ranks = [lbl], []
        for kind in TESTS:
            ise = {}
            for c in CONTROLLERS:
                m = results[kind][lbl].get(c)
                if m is None:
                    row.append("")
                elif "failed" in m:
                    row.append("failed")
                else:
                    row.append(fmt(m["ise"]["x"]))
                    ise[c] = m["ise"]["x"]
            ranks.append(_rank_text(ranking(ise)) if len(ise) == len(CONTROLLERS) else "")
        rows.append(row + ranks)
    return markdown_table(header, rows)


def sampled_row(runs_by_test: dict) -> str:
    """The ISE of the samples (Ts·Σe²), x axis, from the baseline runs."""
    cells = [fmt(runs_by_test[k]["kinematic"][c]["ise_sampled"]["x"]) for k in TESTS for c in CONTROLLERS]
    ranks = [_rank_text(ranking({c: runs_by_test[k]["kinematic"][c]["ise_sampled"]["x"] for c in CONTROLLERS})) for k in TESTS]
    return "| ISE of the samples, Ts·Σe² (baseline) | " + " | ".join(cells + ranks) + " |"


def sweep_table(sweep: dict) -> str:
    header = ["sweep", "value", "controller", "physics step ms", "ISE x kinematic", "ISE x physics", "ratio",
              "max dev mm", "RMS dev mm", "slack %"]
    rows = []
    for name, entries in sweep.items():
        for value, c, m in entries:
            k, p = m["ise_kinematic"]["x"], m["ise_physics"]["x"]
            step = f"{m['physics_step'] * 1e3:.3g}" if "physics_step" in m else "—"
            rows.append([name, f"{value:g}", label(c), step, fmt(k), fmt(p), f"{p / k:.4f}",
                         f"{m['max_deviation'] * 1000:.3f}", f"{m['rms_deviation'] * 1000:.3f}",
                         f"{100 * m['slack_fraction']:.1f}"])
    return markdown_table(header, rows)


def sweep_figure(sweep: dict, path: Path) -> Path:

    plt = pyplot()
    names = list(sweep)
    fig, axes = plt.subplots(1, len(names), figsize=(PAGE, 2.4), squeeze=False)
    for ax, name in zip(axes[0], names):
        for c in CONTROLLERS:
            pts = [(v, m) for v, cc, m in sweep[name] if cc == c]
            ax.plot([v for v, _ in pts], [m["rms_deviation"] * 1000 for _, m in pts], "o-",
                    color=controllers.color(c)[:3], label=label(c))
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel(name)
        ax.set_ylabel("RMS |P_phys − P_kin| [mm]")
        ax.set_title(f"square: physics → kinematic as {name.split(' ')[0]} varies")
    axes[0, 0].legend(loc="best")
    return save_figure(fig, path)


def surface_slope() -> float:
    """s_F(e, 0) / e near the origin: the Fuzzy-SMC's σ against the SMC's σ = e."""

    return float(make_fast_surface()(0.2, 0.0)) / 0.2


def rule_table_asymmetries() -> list[tuple[str, str, str, str, str, str]]:
    """Cell pairs of Table 1 that break s(−e, −∫e) = −s(e, ∫e): (ie, e, out, −ie, −e, out'),
    each pair once (the centre cell is its own mirror: it breaks the symmetry unless Z)."""

    neg = {t: TERMS[len(TERMS) - 1 - i] for i, t in enumerate(TERMS)}
    out = []
    n = len(TERMS)
    for r in range(n):
        for c in range(n):
            a, b = RULE_TABLE[r][c], RULE_TABLE[n - 1 - r][n - 1 - c]
            if neg[a] != b and (r, c) <= (n - 1 - r, n - 1 - c):
                out.append((TERMS[r], TERMS[c], a, TERMS[n - 1 - r], TERMS[n - 1 - c], b))
    return out


def surface_dip() -> float:
    """Largest gap, along ∫e = 0, between s_F and the straight lines through its values at
    the term peaks (max aggregation makes the centroid sag between peaks)."""

    f = make_fast_surface()
    peaks = np.linspace(-INPUT_RANGE, INPUT_RANGE, len(TERMS))
    e = np.linspace(-INPUT_RANGE, INPUT_RANGE, 1201)
    line = np.interp(e, peaks, f(peaks, np.zeros_like(peaks)))
    return float(np.max(np.abs(f(e, np.zeros_like(e)) - line)))


def tuning_lines(tuning: dict, prediction: dict) -> list[str]:
    """What the reproduction search found, matched or not, and why not where it did not."""
    if not tuning:
        return []

    def gains(g):
        return ", ".join(f"{n} {v:.4g}" for n, v in g.items())

    out = []
    for c, t in tuning.items():
        rep, best = t["reproduce"], t["minimise"]
        paper = PAPER_ISE["step"][c]
        if rep["best_value"] < MATCH:
            out.append(f"- {label(c)}: gains {gains(rep['best'])} give the paper's step ISE on our kinematic model "
                       f"(ISE x {fmt(rep['ise_x'])} against {paper:.4f}).")
        else:
            lowest = best["best_value"] / 2  # per axis: the objective is ISE x + y
            why = (f"the lowest ISE the search found for it is {lowest:.6f} per axis (gains {gains(best['best'])}), "
                   f"above the paper's {paper:.4f}, so within these bounds no gains reach it"
                   if lowest > paper else
                   f"the closest point was ISE x {fmt(rep['ise_x'])} at {gains(rep['best'])}: the search budget "
                   f"({rep['evaluations']} runs) ran out before the objective fell below {MATCH:g}")
            out.append(f"- {label(c)}: no gains reproduce the paper's step ISE {paper:.4f} — {why}.")
    if prediction:
        hits = [c for c, v in prediction.items() if v.get("ise_x") is not None
                and abs(v["ise_x"] / PAPER_ISE["square"][c] - 1) < 0.1]
        out.append("- Gains fitted to Table 4 (step) predict Table 5 (square) within 10 % for: "
                   + (", ".join(label(c) for c in hits) or "none") + " (table below).")
    return out


def prediction_table(prediction: dict) -> str:
    header = ["controller", "gains fitted to Table 4", "predicted square ISE x", "Table 5 printed", "predicted / printed"]
    rows = []
    for c, v in prediction.items():
        g = ", ".join(f"{n} {x:.4g}" for n, x in v["gains"].items())
        isx = v.get("ise_x")
        rows.append([label(c), g, fmt(isx), f"{PAPER_ISE['square'][c]:.4f}",
                     "—" if isx is None else f"{isx / PAPER_ISE['square'][c]:.3f}"])
    return markdown_table(header, rows)


def findings(runs_by_test, assumptions, gains) -> list[str]:
    """Sentences that state findings, each computed from this run's numbers."""
    k = {t: runs_by_test[t]["kinematic"] for t in TESTS}
    out = []
    step_x = {c: k["step"][c]["ise"]["x"] for c in CONTROLLERS}
    order = ranking(step_x)
    slope = surface_slope()
    fz_pos = order.index("fuzzy_smc") + 1
    out.append(f"- On the step (kinematic, x) Fuzzy-SMC ranks {fz_pos} of {len(order)} ({_rank_text(order)}). Near the "
               f"origin s_F(e, 0) ≈ {slope:.3f}·e (s_F(0.2, 0) = {slope * 0.2:.4f}) against σ = e for the SMC, so with the "
               f"same k1, δ its switching term k1·σ/(|σ| + δ) is about {1 / slope:.1f}× weaker while the error is small.")
    pi = gains["pi"]
    ts = base_config("step").timing.ts
    kpts = pi.kp * ts
    cont = assumptions["step"].get("continuous control (no sampling)", {}).get("pi", {})
    e0 = abs(base_config("step").scenario.params.target[0] - base_config("step").scenario.start[0])
    sentence = (f"- PI: Kp·Ts = {kpts:.3g}" + (" — deadbeat: the first held command covers the whole step in one period"
                                                if abs(kpts - 1) < 1e-9 else "")
                + f"; sampled ISE x {step_x['pi']:.6f}")
    if "ise" in cont:
        sentence += (f"; under continuous control {cont['ise']['x']:.6f}, against the closed form e0²/(2 Kp) = "
                     f"{e0 ** 2 / (2 * pi.kp):.6f} for Ki = 0")
    samp = k["step"]["pi"]["ise_sampled"]["x"]
    sentence += f". The paper's {PAPER_ISE['step']['pi']:.4f} is {PAPER_ISE['step']['pi'] / samp:.2f}× the ISE of our samples ({samp:.6f})."
    out.append(sentence)
    rel = {c: abs(step_x[c] / PAPER_ISE["step"][c] - 1) for c in CONTROLLERS}
    closest = min(rel, key=rel.get)
    out.append(f"- Closest to the paper's step ISE: {label(closest)} ({step_x[closest]:.6f} against "
               f"{PAPER_ISE['step'][closest]:.4f}, {100 * rel[closest]:.1f} % off); the others are "
               + ", ".join(f"{label(c)} {100 * rel[c]:.0f} %" for c in CONTROLLERS if c != closest) + " off.")
    ratio = {c: k["square"][c]["ise"]["x"] / step_x[c] for c in CONTROLLERS}
    out.append("- Square against step, ISE x: " + ", ".join(f"{label(c)} {ratio[c]:.3f}×" for c in CONTROLLERS)
               + (" — the square's ISE is mostly the initial transient (the path starts at the corner "
                  "(0.2, −0.2) while the effector starts at the origin)" if all(abs(r - 1) < 0.25 for r in ratio.values())
                  else "") + ".")
    full = [(t, lbl, ranking({c: m["ise"]["x"] for c, m in row.items() if "ise" in m}))
            for t in TESTS for lbl, row in assumptions[t].items()
            if sum("ise" in m for m in row.values()) == len(CONTROLLERS)]
    out.append("- Assumption rows in which Fuzzy-SMC has the lowest ISE: "
               + ("; ".join(f"{t}: {lbl}" for t, lbl, r in full if r[0] == "fuzzy_smc") or "none")
               + ". Rows that give the paper's full ranking: "
               + ("; ".join(f"{t}: {lbl}" for t, lbl, r in full if r == PAPER_RANKING) or "none") + ".")
    out.append("- The paper says Fuzzy-SMC overshoots less than SMC and settles faster than PI. Step, kinematic "
               "plant, x: overshoot " + ", ".join(f"{label(c)} {fmt(k['step'][c].get('overshoot_pct', {}).get('x'), '.1f')} %"
                                                  for c in CONTROLLERS)
               + "; 2 % settling time " + ", ".join(f"{label(c)} {fmt(k['step'][c].get('settling_time_s', {}).get('x'), '.2f')} s"
                                                    for c in CONTROLLERS) + ".")
    return out


def fuzzy_findings() -> list[str]:
    asym = rule_table_asymmetries()
    cells = "; ".join(f"(∫e = {a}, e = {b}) → {o} against (∫e = {c}, e = {d}) → {o2}" for a, b, o, c, d, o2 in asym)
    return [("Finding on the fuzzy system itself: Table 1 is antisymmetric" if not asym else
             f"Finding on the fuzzy system itself: Table 1 breaks antisymmetry in {len(asym)} cell pair(s), {cells}, so "
             "s_F(−e, −∫e) = −s_F(e, ∫e) fails where those cells fire")
            + f"; with max aggregation the centroid surface departs from the lines through its peak values by up to "
              f"{surface_dip():.4f} along ∫e = 0."]


def sweep_findings(sweep: dict) -> list[str]:
    out = []
    for name, entries in sweep.items():
        for c in CONTROLLERS:
            pts = sorted((v, m["rms_deviation"]) for v, cc, m in entries if cc == c)
            devs = [d for _, d in pts]
            mono = all(b < a for a, b in zip(devs, devs[1:]))
            best = min(pts, key=lambda p: p[1])
            out.append(f"{label(c)}, {name}: RMS deviation {devs[0] * 1000:.3f} → {devs[-1] * 1000:.3f} mm from "
                       f"{pts[0][0]:g} to {pts[-1][0]:g}, " + ("falling throughout" if mono else f"smallest at {best[0]:g}"))
    slack = [m["slack_fraction"] for e in sweep.values() for _, _, m in e]
    robot = base_config("square").physics
    why = (f"with the tension distribution keeping t_min = {robot.pretension:g} N by {robot.tension_method}"
           if robot.taut else "pure velocity servos hold no pretension")
    return ["- " + "; ".join(out) + ".",
            f"- Slack: a cable is slack during {100 * min(slack):.2f}–{100 * max(slack):.2f} % of these physics runs "
            f"({why}; the kinematic model has no tension at all)."]


def build_report(runs_by_test, assumptions, sweep, tuning, prediction, gains, figures_note: str,
                 duration: float = 110.0, poles=()) -> str:

    t3 = ", ".join(f"{n} {v:g}" for n, v in TABLE3.items())
    b = base_config("step")
    parts = [
        "# Reproducing the paper: PI, SMC and Fuzzy-SMC on the planar 4-cable robot",
        "",
        f"Gains: the paper's Table 3 ({t3}). Controller sampled every "
        f"Ts = {b.timing.ts:g} s with a zero-order hold, ∫e by {b.params_of('pi').integral_rule} Euler, {duration:g} s per "
        "test, ISE = ∫e² dt on the 1 ms grid unless a row says otherwise. Δ1 = SMC vs Fuzzy-SMC, Δ2 = PI vs Fuzzy-SMC "
        "(the tables' usage; Eq. 26-27 label e1..e3 differently).",
        "",
        "## Table 4: step change reference (0, 0) → (0.2, −0.2)",
        "",
        tables_side_by_side("step", runs_by_test["step"]),
        "",
        "## Table 5: square, side 0.4 m, one counter-clockwise lap",
        "",
        tables_side_by_side("square", runs_by_test["square"]),
        "",
    ]
    for kind in TESTS:
        p = PAPER_ISE[kind]
        d1 = delta_pct(p["smc"], p["fuzzy_smc"])
        d2 = delta_pct(p["pi"], p["fuzzy_smc"])
        bad = [(n, pr, rc) for n, pr, rc in (("Δ1", PAPER_DELTA[kind][0], d1), ("Δ2", PAPER_DELTA[kind][1], d2))
               if abs(pr - rc) > 0.01]
        parts.append(f"Table {4 if kind == 'step' else 5}: " + (
            "its printed Δ values follow from its own ISE values." if not bad else
            "; ".join(f"printed {n} = {pr:.2f} does not follow from its own ISE values, which give {rc:.2f}" for n, pr, rc in bad)
            + "."))
    parts += ["", "## Does the paper's ranking hold with its Table 3 gains?", "", *verdict(runs_by_test), "",
              "## What the numbers show", "", *findings(runs_by_test, assumptions, gains), *tuning_lines(tuning, prediction),
              "", "## Assumption study (kinematic plant, ISE of x)", "", assumption_table(assumptions), sampled_row(runs_by_test),
              "", *fuzzy_findings(), ""]
    if poles:

        parts += ["## Linear analysis (sampled kinematic plant, per axis)", "",
                  "Each controller's law linearised about e = ∫e = 0 on P_{k+1} = P_k + Ts·v_k, the controller "
                  "seeing P_{k−d} (`cddr_mj.linear`):", "", poles_markdown(poles), "",
                  *poles_findings(poles), ""]
    if tuning:
        rows = []
        for c, t in tuning.items():
            best, rep = t["minimise"], t["reproduce"]
            g1 = ", ".join(f"{n} {v:.4g}" for n, v in best["best"].items())
            g2 = ", ".join(f"{n} {v:.4g}" for n, v in rep["best"].items())
            match = "" if rep["best_value"] < MATCH else " (not matched)"
            rows.append([label(c), g1, fmt(best["best_value"]), str(best["evaluations"]), g2 + match,
                         "" if rep["ise_x"] is None else fmt(rep["ise_x"]), f"{PAPER_ISE['step'][c]:.4f}", str(rep["evaluations"])])
        parts += ["## Gain tuning (step test, kinematic plant)", "",
                  markdown_table(["controller", "gains that minimise ISE x + y", "ISE x + y", "runs",
                                  "gains that reproduce the paper's ISE", "ISE x reached", "paper", "runs"], rows)]
        parts += ["", "Search bounds: each controller's `tunable` (controllers.py). Landscapes: tune_<controller>.png "
                  "(grid over the first two gains, log10 of the objective).", ""]
        if prediction:
            parts += ["### Gains fitted to Table 4 predict Table 5", "", prediction_table(prediction), ""]
    if sweep:
        parts += ["## Kinematic vs physics", "",
                  "Per controller at the defaults: see each test's report.md. Sweeps on the square test, physics plant "
                  "against the kinematic one:", "", sweep_table(sweep), "", *sweep_findings(sweep), "", "![sweep](sweep.png)", ""]
    parts += [figures_note, ""]
    return "\n".join(parts)


def run_paper(a) -> int:
    """Entry from the CLI (`a`: the parsed `paper` options)."""

    duration = a.duration
    if duration is not None and duration <= 0:
        raise ConfigError(f"--duration must be > 0, got {duration:g}")
    if a.tune_evals < 0:
        raise ConfigError(f"--tune-evals must be >= 0, got {a.tune_evals}")
    if a.workers is not None and a.workers < 1:
        raise ConfigError(f"--workers must be >= 1, got {a.workers}")
    for t in TESTS:
        base_config(t, duration)  # refuses a bad duration before a directory exists
    check_writable(a.out)
    workers = a.workers or os.cpu_count() or 1
    say = (lambda *m: None) if a.quiet else (lambda *m: print(*m, file=sys.stderr))
    with run_directory(a.out, f"paper-{utc_stamp()}") as rd:
        rd.write_json("config.json", {"config": {t: base_config(t, duration).to_dict() for t in TESTS},
                                      "versions": versions(), "kv_sweep": KV_SWEEP, "mass_sweep": MASS_SWEEP,
                                      "tune_evals": a.tune_evals})
        runs_by_test = {}
        for t in TESTS:
            say(f"[paper] {t}: {len(CONTROLLERS)} controllers on both plants")
            res = run_all(base_config(t, duration), workers=workers)
            runs_by_test[t] = res.metrics
            (rd.path / t).mkdir()
            write_results(res, rd.path / t)
            if not a.no_figures:

                write_figures(res, rd.path / t)
        with default_executor(workers) as ex:
            say("[paper] assumption study")
            jobs = [(t, lbl, c, (cfg.to_dict(), c, mode)) for t in TESTS for lbl, cfg, ctrls, mode in variants(t, duration) for c in ctrls]
            out = list(ex.map(_metrics_of, [j[3] for j in jobs]))
            assumptions = {t: {} for t in TESTS}
            for (t, lbl, c, _), m in zip(jobs, out):
                assumptions[t].setdefault(lbl, {})[c] = m
            say("[paper] kv and mass sweeps")
            sq = base_config("square", duration)
            sweep_jobs = []
            for F in (50.0, 1e4):
                for kv in KV_SWEEP:
                    sweep_jobs += [(f"kv (force limit {F:g} N)", kv, c, sq.with_physics(kv=kv, force_limit=F))
                                   for c in CONTROLLERS]
            for mass in MASS_SWEEP:
                sweep_jobs += [("mass kg (kv 100, 50 N)", mass, c, dataclasses.replace(sq, robot=RobotConfig(mass=mass))) for c in CONTROLLERS]
            sw_out = list(ex.map(_deviation_of, [(j[3].to_dict(), j[2]) for j in sweep_jobs]))
            sweep: dict = {}
            for (name, value, c, _), m in zip(sweep_jobs, sw_out):
                sweep.setdefault(name, []).append((value, c, m))
            tuning, prediction = {}, {}
            if a.tune_evals > 0:
                for c in CONTROLLERS:
                    say(f"[paper] tuning {c}")
                    cfg = base_config("step", duration, (c,), ("kinematic",))
                    names = tuple(list(cfg_tunable(c))[:2])
                    best = tune(cfg, c, "kinematic", names, grid=5, max_evals=a.tune_evals, executor=ex)
                    target = (PAPER_ISE["step"][c],) * 2
                    rep = tune(cfg, c, "kinematic", names, grid=5, max_evals=a.tune_evals, executor=ex, target=target)
                    landscape_figure(best, rd.file(f"tune_{c}.png"), f"{label(c)}: step, kinematic, ISE x + y")
                    rep_m = _metrics_of((cfg.replace_params(c, **rep.best).to_dict(), c, "sampled"))
                    tuning[c] = {"minimise": best.to_dict(), "reproduce": {**rep.to_dict(), "ise_x": rep_m.get("ise", {}).get("x")}}
                    sq_c = base_config("square", duration, (c,), ("kinematic",))
                    pm = _metrics_of((sq_c.replace_params(c, **rep.best).to_dict(), c, "sampled"))
                    prediction[c] = {"gains": rep.best, "ise_x": pm.get("ise", {}).get("x")}
        sweep_figure(sweep, rd.file("sweep.png"))
        note = ("Figures of each test are in step/ and square/ (xy_path, xy_zoom, position_time, error_time, cables, "
                "tensions, kinematic_vs_physics, fuzzy surface)." if not a.no_figures else "")
        gains = base_config("step", duration).controller_params

        poles = poles_table(base_config("step", duration))
        report = build_report(runs_by_test, assumptions, sweep, tuning, prediction, gains, note,
                              base_config("step", duration).scenario.duration, poles=poles)
        rd.write_json("metrics.json", {"scenario": "paper", "tests": {t: {"scenario": t, "runs": runs_by_test[t]} for t in TESTS},
                                       "assumptions": assumptions,
                                       "sweep": {k: [[v, c, m] for v, c, m in e] for k, e in sweep.items()},
                                       "tuning": tuning, "prediction": prediction,
                                       "linear": [{"controller": p.controller, "delay": p.delay, "kp": p.kp, "ki": p.ki,
                                                   "largest_abs_z": p.radius,
                                                   "poles": [[z.real, z.imag] for z in p.poles]} for p in poles]})
        rd.write_text("report.md", report)

        write_index(rd.path)
    if not a.quiet:
        try:
            flags.safe_print(report, f"wrote {rd.final}")
        except OSError:
            pass
    return 0


def cfg_tunable(c: str) -> dict:

    return controllers.tunable(c)
