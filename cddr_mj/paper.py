"""`python -m cddr_mj.run paper`: the paper's two tests with its three controllers on both
plants, our Tables 4 and 5 beside the paper's, the ranking verdict, an assumption study,
gain tuning, and the kinematic-vs-physics study with a servo-gain and mass sweep."""

from __future__ import annotations

import dataclasses
import os
from pathlib import Path


from .analysis import AXES, delta_pct
from .config import CONTROLLERS, RobotConfig, RunConfig, ScenarioConfig, VideoConfig
from .report import LABELS, fmt

# Tables 4 and 5 as printed (X and Y rows are equal in the paper).
PAPER_ISE = {
    "step": {"pi": 0.0080, "smc": 0.0039, "fuzzy_smc": 0.0017},
    "square": {"pi": 0.0090, "smc": 0.0038, "fuzzy_smc": 0.0018},
}
PAPER_DELTA = {"step": (78.57, 129.89), "square": (78.57, 133.33)}
PAPER_RANKING = ("fuzzy_smc", "smc", "pi")  # lowest ISE first
TESTS = ("step", "square")
KV_SWEEP = (25.0, 50.0, 100.0, 200.0, 500.0, 1000.0)
MASS_SWEEP = (0.02, 0.1, 0.5)


def _metrics_of(args) -> dict:
    """One run, by config dict, controller and plant; returns its metrics (picklable)."""
    from .analysis import metrics
    from .simulation import SimulationError, simulate, simulate_continuous

    cfg_dict, controller, plant = args
    cfg = RunConfig.from_dict(cfg_dict)
    try:
        tr = simulate_continuous(cfg, controller) if plant == "kinematic-continuous" else simulate(cfg, controller, plant)
    except SimulationError as exc:
        return {"failed": str(exc)}
    return metrics(tr, cfg.scenario)


def _deviation_of(args) -> dict:
    from .analysis import compare_plants, metrics
    from .simulation import simulate

    cfg_dict, controller = args
    cfg = RunConfig.from_dict(cfg_dict)
    k, p = simulate(cfg, controller, "kinematic"), simulate(cfg, controller, "physics")
    m = metrics(p, cfg.scenario)
    return {"ise_physics": m["ise"], "ise_kinematic": metrics(k, cfg.scenario)["ise"],
            "slack_fraction": m["slack_fraction"], "tension_max": m["tension_max"], **compare_plants(k, p)}


def base_config(kind: str, duration: float | None = None) -> RunConfig:
    sc = ScenarioConfig(kind=kind) if duration is None else ScenarioConfig(kind=kind, duration=duration)
    return RunConfig(scenario=sc, video=VideoConfig(enabled=False))


def variants(kind: str, duration: float | None) -> list[tuple[str, RunConfig, tuple[str, ...], str]]:
    """(label, config, controllers, plant) of the assumption study, all on the kinematic plant."""
    b = base_config(kind, duration)
    g, t = b.gains, b.timing
    rep = dataclasses.replace
    return [
        ("baseline: Ts 0.1 s, forward-Euler ∫e, sigmoid, 101 points", b, CONTROLLERS, "kinematic"),
        ("continuous control (no sampling)", b, CONTROLLERS, "kinematic-continuous"),
        ("∫e by backward Euler", rep(b, timing=rep(t, integral_rule="backward")), CONTROLLERS, "kinematic"),
        ("∫e by trapezoid", rep(b, timing=rep(t, integral_rule="trapezoid")), CONTROLLERS, "kinematic"),
        ("SMC with sign(σ) (Eq. 17)", rep(b, gains=rep(g, smc_switch="sign")), ("smc",), "kinematic"),
        ("Fuzzy-SMC law: s_F directly", rep(b, gains=rep(g, fuzzy_law="direct")), ("fuzzy_smc",), "kinematic"),
        ("fuzzy output universe: 21 points", rep(b, gains=rep(g, fuzzy_output_points=21)), ("fuzzy_smc",), "kinematic"),
        ("fuzzy output universe: 1001 points", rep(b, gains=rep(g, fuzzy_output_points=1001)), ("fuzzy_smc",), "kinematic"),
    ]


def ranking(ise: dict[str, float]) -> tuple[str, ...]:
    return tuple(sorted(ise, key=ise.get))


def _rank_text(r) -> str:
    return " < ".join(LABELS[c] for c in r)


def tables_side_by_side(kind: str, runs: dict) -> str:
    """Rows: the paper's printed values, Δ recomputed from them, and ours on each plant."""
    p = PAPER_ISE[kind]
    d1p, d2p = PAPER_DELTA[kind]
    header = ["source", "axis", "PI", "SMC", "Fuzzy-SMC", "Δ1 %", "Δ2 %"]
    rows = [["paper, as printed", "X, Y", fmt(p["pi"], ".4f"), fmt(p["smc"], ".4f"), fmt(p["fuzzy_smc"], ".4f"),
             fmt(d1p, ".2f"), fmt(d2p, ".2f")],
            ["paper, Δ recomputed from its ISE", "X, Y", "", "", "",
             fmt(delta_pct(p["smc"], p["fuzzy_smc"]), ".2f"), fmt(delta_pct(p["pi"], p["fuzzy_smc"]), ".2f")]]
    for plant, key, label in (("kinematic", "ise", "ours, kinematic, ∫e² dt"),
                              ("kinematic", "ise_sampled", "ours, kinematic, Ts·Σe²"),
                              ("physics", "ise", "ours, physics, ∫e² dt")):
        for a in AXES:
            v = {c: runs[plant][c][key][a] for c in CONTROLLERS}
            rows.append([label, a.upper()] + [fmt(v[c]) for c in CONTROLLERS]
                        + [fmt(delta_pct(v["smc"], v["fuzzy_smc"]), ".2f"), fmt(delta_pct(v["pi"], v["fuzzy_smc"]), ".2f")])
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(lines)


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
    header = ["variant"] + [f"{kind} {LABELS[c]}" for kind in TESTS for c in CONTROLLERS] + ["step ranking", "square ranking"]
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    labels = [lbl for lbl, *_ in variants("step", None)]
    for lbl in labels:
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
            ranks.append(_rank_text(ranking(ise)) if len(ise) == 3 else "")
        lines.append("| " + " | ".join(row + ranks) + " |")
    return "\n".join(lines)


def sampled_row(runs_by_test: dict) -> str:
    """The ISE of the samples (Ts·Σe²), x axis, from the baseline runs."""
    cells = [fmt(runs_by_test[k]["kinematic"][c]["ise_sampled"]["x"]) for k in TESTS for c in CONTROLLERS]
    ranks = [_rank_text(ranking({c: runs_by_test[k]["kinematic"][c]["ise_sampled"]["x"] for c in CONTROLLERS})) for k in TESTS]
    return "| ISE of the samples, Ts·Σe² (baseline) | " + " | ".join(cells + ranks) + " |"


def sweep_table(sweep: dict) -> str:
    header = ["sweep", "value", "controller", "ISE x kinematic", "ISE x physics", "ratio", "max dev mm", "RMS dev mm", "slack %"]
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for name, entries in sweep.items():
        for value, c, m in entries:
            k, p = m["ise_kinematic"]["x"], m["ise_physics"]["x"]
            lines.append(f"| {name} | {value:g} | {LABELS[c]} | {fmt(k)} | {fmt(p)} | {p / k:.4f} | "
                         f"{m['max_deviation'] * 1000:.3f} | {m['rms_deviation'] * 1000:.3f} | {100 * m['slack_fraction']:.1f} |")
    return "\n".join(lines)


def sweep_figure(sweep: dict, path: Path) -> Path:
    from .plots import PAGE, _plt
    from .rendering import CONTROLLER_RGBA

    plt = _plt()
    names = list(sweep)
    fig, axes = plt.subplots(1, len(names), figsize=(PAGE, 2.4), squeeze=False)
    for ax, name in zip(axes[0], names):
        for c in CONTROLLERS:
            pts = [(v, m) for v, cc, m in sweep[name] if cc == c]
            ax.plot([v for v, _ in pts], [m["rms_deviation"] * 1000 for _, m in pts], "o-",
                    color=CONTROLLER_RGBA[c][:3], label=LABELS[c])
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel(name)
        ax.set_ylabel("RMS |P_phys − P_kin| [mm]")
        ax.set_title(f"square: physics → kinematic as {name.split(' ')[0]} varies")
    axes[0, 0].legend(loc="best")
    fig.savefig(path)
    plt.close(fig)
    return path


def surface_slope() -> float:
    """s_F(e, 0) / e near the origin: the Fuzzy-SMC's σ against the SMC's σ = e."""
    from .fuzzy import make_fast_surface

    return float(make_fast_surface()(0.2, 0.0)) / 0.2


def tuning_lines(tuning: dict) -> list[str]:
    """What the reproduction search found, matched or not, against Table 3's gains."""
    if not tuning:
        return []
    def gains(t):
        return ", ".join(f"{n} {v:.3g}" for n, v in t["reproduce"]["best"].items())

    hit = [c for c, t in tuning.items() if t["reproduce"]["best_value"] < 1e-3]
    miss = [c for c in tuning if c not in hit]
    out = []
    if hit:
        out.append("- Gains that give the paper's printed step ISE on our kinematic model: "
                   + "; ".join(f"{LABELS[c]} {gains(tuning[c])} (ISE x {fmt(tuning[c]['reproduce']['ise_x'])})" for c in hit)
                   + " — against Table 3's Kp 10, Ki 0.08, λ 0.5, k1 1, δ 0.1.")
    if miss:
        out.append("- Not matched within the search budget (the closest point found): "
                   + "; ".join(f"{LABELS[c]} {gains(tuning[c])} (ISE x {fmt(tuning[c]['reproduce']['ise_x'])})" for c in miss) + ".")
    return out


def build_report(runs_by_test, assumptions, sweep, tuning, figures_note: str, duration: float = 110.0) -> str:
    k = {t: runs_by_test[t]["kinematic"] for t in TESTS}
    slope = surface_slope()
    full_rows = []
    for t in TESTS:
        for lbl, row in assumptions[t].items():
            ise = {c: m["ise"]["x"] for c, m in row.items() if "ise" in m}
            if len(ise) == 3:
                full_rows.append((t, lbl, ranking(ise)))
    fuzzy_best = "; ".join(f"{t}: {lbl}" for t, lbl, r in full_rows if r[0] == "fuzzy_smc") or "none"
    paper_rows = "; ".join(f"{t}: {lbl}" for t, lbl, r in full_rows if r == PAPER_RANKING) or "none"
    parts = [
        "# Reproducing the paper: PI, SMC and Fuzzy-SMC on the planar 4-cable robot",
        "",
        "Gains: the paper's Table 3 (Kp 10, Ki 0.08, λ 0.5, k1 1, δ 0.1). Controller sampled every "
        f"Ts = 0.1 s with a zero-order hold, ∫e by forward Euler, {duration:g} s per test, ISE = ∫e² dt on the "
        "1 ms grid unless a row says otherwise. Δ1 = SMC vs Fuzzy-SMC, Δ2 = PI vs Fuzzy-SMC "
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
        "Table 5's printed Δ1 = 78.57 does not follow from its own ISE values, which give "
        f"{delta_pct(0.0038, 0.0018):.2f}; 78.57 is Table 4's Δ1 (0.0039 vs 0.0017), apparently copied. "
        "Table 4's Δ1 and both Δ2 values do follow from the printed ISE values.",
        "",
        "## Does the paper's ranking hold with its Table 3 gains?",
        "",
        *verdict(runs_by_test),
        "",
        "## Why the numbers differ",
        "",
        f"- Fuzzy-SMC is the slowest of the three here because its sliding variable is small: near the "
        f"origin s_F(e, 0) ≈ {slope:.3f}·e (s_F(0.2, 0) = {slope * 0.2:.4f}), against σ = e for the SMC, so "
        f"k1·σ/(|σ| + δ) pulls about {1 / slope:.1f}× less while the error is small; and the centroid of "
        "the 7-term output saturates at ±0.533, not ±0.6. Assumption rows in which Fuzzy-SMC has the "
        f"lowest ISE of the three: {fuzzy_best}.",
        f"- PI is deadbeat at the paper's sample time: Kp·Ts = 1, so the first held command covers the "
        f"whole step in one period (ISE {k['step']['pi']['ise']['x']:.6f}, about e0²·Ts/3 = "
        f"{0.04 * 0.1 / 3:.6f} per axis, plus the slow Ki tail). Under continuous control the same PI "
        f"gives e0²/(2 Kp) = 0.002 per axis. The paper's 0.0080 is twice the ISE of our samples "
        f"({k['step']['pi']['ise_sampled']['x']:.6f}).",
        f"- Our SMC is closest to the paper: {k['step']['smc']['ise']['x']:.6f} (step) and "
        f"{k['square']['smc']['ise']['x']:.6f} (square) against 0.0039 and 0.0038.",
        f"- Assumption rows that give the paper's ranking: {paper_rows}.",
        "- The paper says Fuzzy-SMC overshoots less than SMC and settles faster than PI. Step, kinematic "
        "plant, x: overshoot " + ", ".join(f"{LABELS[c]} {fmt(k['step'][c].get('overshoot_pct', {}).get('x'), '.1f')} %"
                                          for c in CONTROLLERS)
        + "; 2 % settling time " + ", ".join(f"{LABELS[c]} {fmt(k['step'][c].get('settling_time_s', {}).get('x'), '.2f')} s"
                                            for c in CONTROLLERS) + ".",
        *tuning_lines(tuning),
        "- The square is mostly its initial transient: the reference starts at the corner (0.2, −0.2) "
        "while the effector starts at the origin, so the square's ISE nearly equals the step's.",
        "",
        "## Assumption study (kinematic plant, ISE of x)",
        "",
        assumption_table(assumptions),
        sampled_row(runs_by_test),
        "",
        "Finding on the fuzzy system itself: Table 1 is antisymmetric except for one cell pair, "
        "(∫e = NB, e = PS) → NS against (∫e = PB, e = NS) → PM, so s_F(−e, −∫e) = −s_F(e, ∫e) fails "
        "where those cells fire; and with max aggregation the centroid surface dips by up to ~0.006 "
        "between the term peaks (tests/test_fuzzy.py).",
        "",
    ]
    if tuning:
        parts += ["## Gain tuning (step test, kinematic plant)", "",
                  "| controller | gains that minimise ISE x + y | ISE x + y | runs | gains that reproduce the paper's ISE | ISE x reached | paper | runs |",
                  "|---|---|---|---|---|---|---|---|"]
        for c, t in tuning.items():
            best, rep = t["minimise"], t["reproduce"]
            g1 = ", ".join(f"{n} {v:.4g}" for n, v in best["best"].items())
            g2 = ", ".join(f"{n} {v:.4g}" for n, v in rep["best"].items())
            ok = "" if rep["ise_x"] is None else fmt(rep["ise_x"])
            match = "" if rep["best_value"] < 1e-3 else " (not matched within the search budget)"
            parts.append(f"| {LABELS[c]} | {g1} | {fmt(best['best_value'])} | {best['evaluations']} | {g2}{match} | "
                         f"{ok} | {PAPER_ISE['step'][c]:.4f} | {rep['evaluations']} |")
        parts += ["", "Landscapes: tune_<controller>.png (grid over the first two gains, log10 of the objective).", ""]
    if sweep:
        parts += ["## Kinematic vs physics", "",
                  "Per controller at the defaults (0.1 kg, kv 100, 50 N): see each test's report.md. Sweeps on the "
                  "square test, physics plant against the kinematic one:", "", sweep_table(sweep), "",
                  "With a force limit that does not bind, stiffer servos bring the physics run towards the kinematic "
                  "one, but not all the way at Ts = 0.1 s: the held cable-rate vector J(P_k)·v stops being consistent "
                  "as the pose moves, and four one-sided servos resolve that inconsistency by which cables pull, not "
                  "by the least squares of J* (tests/test_closed_loop.py: with Ts = 10 ms and a 0.2 ms step the "
                  "two agree within 1 %). With the 50 N limit binding at 1 ms steps, kv beyond ~200 makes the "
                  "deviation grow again: an implicit-integration effect of saturated velocity servos. The kinematic "
                  "model has no tension at all; with pure velocity servos the physics plant holds no pretension, "
                  "so at rest every cable is slack.", "", "![sweep](sweep.png)", ""]
    parts += [figures_note, ""]
    return "\n".join(parts)


def run_paper(a) -> int:
    """Entry from the CLI (`a`: the parsed run arguments)."""
    import sys

    from .experiment import run_all, versions, write_results
    from .rundir import RunDir, check_writable, utc_stamp
    from .tune import default_executor, landscape_figure, tune

    duration = a.duration if a.duration != ScenarioConfig().duration else None
    check_writable(a.out)
    rd = RunDir(a.out, f"paper-{utc_stamp()}")
    try:
        say = (lambda *m: None) if a.quiet else (lambda *m: print(*m, file=sys.stderr))
        rd.write_json("config.json", {"config": {t: base_config(t, duration).to_dict() for t in TESTS},
                                      "versions": versions(), "kv_sweep": KV_SWEEP, "mass_sweep": MASS_SWEEP})
        runs_by_test, results = {}, {}
        for t in TESTS:
            say(f"[paper] {t}: 3 controllers on both plants")
            res = run_all(base_config(t, duration), workers=os.cpu_count() or 1)
            results[t], runs_by_test[t] = res, res.metrics
            (rd.path / t).mkdir()
            write_results(res, rd.path / t)
            if not a.no_figures:
                from .plots import write_figures

                write_figures(res, rd.path / t)
        with default_executor() as ex:
            say("[paper] assumption study")
            jobs = [(t, lbl, c, (cfg.to_dict(), c, plant)) for t in TESTS for lbl, cfg, ctrls, plant in variants(t, duration) for c in ctrls]
            out = list(ex.map(_metrics_of, [j[3] for j in jobs]))
            assumptions = {t: {} for t in TESTS}
            for (t, lbl, c, _), m in zip(jobs, out):
                assumptions[t].setdefault(lbl, {})[c] = m
            say("[paper] kv and mass sweeps")
            sq = base_config("square", duration)
            sweep_jobs = []
            for F in (50.0, 1e4):
                for kv in KV_SWEEP:
                    sweep_jobs += [(f"kv (force limit {F:g} N)", kv, c, dataclasses.replace(sq, robot=RobotConfig(kv=kv, force_limit=F)))
                                   for c in CONTROLLERS]
            for mass in MASS_SWEEP:
                sweep_jobs += [("mass kg (kv 100, 50 N)", mass, c, dataclasses.replace(sq, robot=RobotConfig(mass=mass))) for c in CONTROLLERS]
            sw_out = list(ex.map(_deviation_of, [(j[3].to_dict(), j[2]) for j in sweep_jobs]))
            sweep: dict = {}
            for (name, value, c, _), m in zip(sweep_jobs, sw_out):
                sweep.setdefault(name, []).append((value, c, m))
            tuning = {}
            if a.tune_evals > 0:
                for c in CONTROLLERS:
                    say(f"[paper] tuning {c}")
                    cfg = dataclasses.replace(base_config("step", duration), controllers=(c,), plants=("kinematic",), figures=False)
                    names = ("kp", "ki") if c == "pi" else ("lam", "k1")
                    best = tune(cfg, c, "kinematic", names, grid=4, max_evals=a.tune_evals, executor=ex)
                    target = (PAPER_ISE["step"][c],) * 2
                    rep = tune(cfg, c, "kinematic", names, grid=4, max_evals=a.tune_evals, executor=ex, target=target)
                    landscape_figure(best, rd.file(f"tune_{c}.png"), f"{LABELS[c]}: step, kinematic, ISE x + y")
                    rep_m = _metrics_of((dataclasses.replace(cfg, gains=dataclasses.replace(cfg.gains, **rep.best)).to_dict(), c, "kinematic"))
                    tuning[c] = {"minimise": best.to_dict(), "reproduce": {**rep.to_dict(), "ise_x": rep_m.get("ise", {}).get("x")}}
        sweep_figure(sweep, rd.file("sweep.png"))
        note = ("Figures of each test are in step/ and square/ (xy_path, xy_zoom, position_time, error_time, cables, "
                "tensions, kinematic_vs_physics, fuzzy surface)." if not a.no_figures else "")
        report = build_report(runs_by_test, assumptions, sweep, tuning, note, base_config("step", duration).scenario.duration)
        rd.write_json("metrics.json", {"scenario": "paper", "tests": {t: {"scenario": t, "runs": runs_by_test[t]} for t in TESTS},
                                       "assumptions": assumptions,
                                       "sweep": {k: [[v, c, m] for v, c, m in e] for k, e in sweep.items()},
                                       "tuning": tuning})
        rd.write_text("report.md", report)
        path = rd.complete()
    except BaseException as exc:
        rd.fail(exc)
        raise
    if not a.quiet:
        print(report)
        print(f"wrote {path}")
    return 0
