"""The paper report's tables and finding sentences from hand-made numbers: each cell and
each sentence written out by hand, so a slip in a column, a format or a comparison shows."""

from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from cddr_mj.analysis.linear import Poles
from cddr_mj.control.fuzzy import make_surface
from cddr_mj.studies import paper

C = ("pi", "smc", "fuzzy_smc")


def m(x, y=None, **more):
    """A controller's metrics with ISE x (and y)."""
    return {"ise": {"x": x, "y": x if y is None else y}, **more}


def test_tables_side_by_side_by_hand():
    """The printed row, the Δ recomputed from it, then ours per plant and axis with Δ1 = SMC vs
    Fuzzy-SMC and Δ2 = PI vs Fuzzy-SMC from the same row's cells."""

    def plant(key_vals):
        return {c: {k: {"x": v[0][i], "y": v[1][i]} for k, v in key_vals.items()} for i, c in enumerate(C)}

    runs = {"kinematic": plant({"ise": ((0.003, 0.002, 0.001), (0.004, 0.002, 0.002)),
                                "ise_sampled": ((0.005, 0.003, 0.001), (0.0006, 0.0003, 0.0001))}),
            "physics": plant({"ise": ((0.002, 0.004, 0.001), (0.001, 0.001, 0.003))})}
    assert paper.tables_side_by_side("step", runs).splitlines() == [
        "| source | axis | PI | SMC | Fuzzy-SMC | Δ1 % | Δ2 % |",
        "|---|---|---|---|---|---|---|",
        "| paper, as printed | X, Y | 0.0080 | 0.0039 | 0.0017 | 78.57 | 129.89 |",
        "| paper, Δ recomputed from its ISE | X, Y |  |  |  | 78.57 | 129.90 |",
        "| ours, kinematic, ∫e² dt | X | 0.003000 | 0.002000 | 0.001000 | 66.67 | 100.00 |",
        "| ours, kinematic, ∫e² dt | Y | 0.004000 | 0.002000 | 0.002000 | 0.00 | 66.67 |",
        "| ours, kinematic, Ts·Σe² | X | 0.005000 | 0.003000 | 0.001000 | 100.00 | 133.33 |",
        "| ours, kinematic, Ts·Σe² | Y | 0.0006 | 0.0003 | 0.0001 | 100.00 | 142.86 |",
        "| ours, physics, ∫e² dt | X | 0.002000 | 0.004000 | 0.001000 | 120.00 | 66.67 |",
        "| ours, physics, ∫e² dt | Y | 0.001000 | 0.001000 | 0.003000 | -100.00 | -100.00 |",
    ]
    square = paper.tables_side_by_side("square", runs).splitlines()
    assert square[2] == "| paper, as printed | X, Y | 0.0090 | 0.0038 | 0.0018 | 78.57 | 133.33 |"
    assert square[3] == "| paper, Δ recomputed from its ISE | X, Y |  |  |  | 71.43 | 133.33 |"


def test_assumption_table_and_sampled_row_by_hand():
    """A cell per test and controller (ISE x; 'failed', or blank where the variant did not run
    it); the ranking only where all three ran."""
    results = {"step": {"a": {"pi": m(0.003), "smc": m(0.002), "fuzzy_smc": m(0.001)},
                        "b": {"smc": m(0.0005)}},
               "square": {"a": {"pi": m(0.001), "smc": m(0.002), "fuzzy_smc": {"failed": "diverged"}},
                          "b": {"pi": m(0.002, 9.0), "smc": m(0.003, 0.0), "fuzzy_smc": m(0.001, 9.0)}}}
    assert paper.assumption_table(results).splitlines() == [
        "| variant | step PI | step SMC | step Fuzzy-SMC | square PI | square SMC | square Fuzzy-SMC | step ranking "
        "| square ranking |",
        "|---|---|---|---|---|---|---|---|---|",
        "| a | 0.003000 | 0.002000 | 0.001000 | 0.001000 | 0.002000 | failed | Fuzzy-SMC < SMC < PI |  |",
        "| b |  | 0.0005 |  | 0.002000 | 0.003000 | 0.001000 |  | Fuzzy-SMC < PI < SMC |",
    ]
    runs = {t: {"kinematic": {c: {"ise_sampled": {"x": v, "y": 1.0}} for c, v in zip(C, vals)}}
            for t, vals in (("step", (0.001, 0.002, 0.003)), ("square", (0.005, 0.004, 0.006)))}
    assert paper.sampled_row(runs) == ("| ISE of the samples, Ts·Σe² (baseline) | 0.001000 | 0.002000 | 0.003000 | "
                                       "0.005000 | 0.004000 | 0.006000 | PI < SMC < Fuzzy-SMC | SMC < PI < Fuzzy-SMC |")


def test_sweep_table_by_hand():
    """ISE x of both plants, their ratio, max and RMS deviation in mm, slack in %, the physics
    step in ms where the run gave it."""
    sweep = {"kv (servo gain)": [(25.0, "pi", {"ise_kinematic": {"x": 0.002, "y": 1.0}, "ise_physics": {"x": 0.003, "y": 2.0},
                                              "physics_step": 0.00025, "max_deviation": 0.0012345,
                                              "rms_deviation": 0.0004321, "slack_fraction": 0.0123})],
             "mass kg": [(0.5, "fuzzy_smc", {"ise_kinematic": {"x": 0.004}, "ise_physics": {"x": 0.001},
                                             "max_deviation": 0.02, "rms_deviation": 0.01, "slack_fraction": 0.5})]}
    assert paper.sweep_table(sweep).splitlines()[2:] == [
        "| kv (servo gain) | 25 | PI | 0.25 | 0.002000 | 0.003000 | 1.5000 | 1.234 | 0.432 | 1.2 |",
        "| mass kg | 0.5 | Fuzzy-SMC | — | 0.004000 | 0.001000 | 0.2500 | 20.000 | 10.000 | 50.0 |",
    ]


def test_tuning_lines_and_prediction_table_by_hand():
    """Matched: the gains and the ISE reached. Not matched: the lowest ISE found per axis
    where it lies above the paper's (no gains reach it), else the closest point and the budget
    that ran out. The prediction line names the controllers within 10 % of Table 5."""
    tuning = {
        "pi": {"reproduce": {"best_value": 1e-4, "best": {"kp": 12.5, "ki": 0.1}, "ise_x": 0.008, "evaluations": 30},
               "minimise": {"best_value": 0.001, "best": {"kp": 40.0, "ki": 0.0}, "evaluations": 20}},
        "smc": {"reproduce": {"best_value": 0.5, "best": {"lam": 0.75, "k1": 1.5}, "ise_x": 0.0045, "evaluations": 30},
                "minimise": {"best_value": 0.01, "best": {"lam": 0.5, "k1": 2.0}, "evaluations": 20}},
        "fuzzy_smc": {"reproduce": {"best_value": 0.2, "best": {"lam": 1.25, "k1": 3.0}, "ise_x": 0.0021,
                                    "evaluations": 40},
                      "minimise": {"best_value": 0.002, "best": {"lam": 2.0, "k1": 4.0}, "evaluations": 20}},
    }
    prediction = {"pi": {"gains": {"kp": 12.5, "ki": 0.1}, "ise_x": 0.0095},
                  "smc": {"gains": {"lam": 0.75, "k1": 1.5}, "ise_x": 0.005},
                  "fuzzy_smc": {"gains": {"lam": 1.25, "k1": 3.0}, "ise_x": None}}
    assert paper.tuning_lines(tuning, prediction) == [
        "- PI: gains kp 12.5, ki 0.1 give the paper's step ISE on our kinematic model (ISE x 0.008000 against 0.0080).",
        "- SMC: no gains reproduce the paper's step ISE 0.0039 — the lowest ISE the search found for it is 0.005000 per "
        "axis (gains lam 0.5, k1 2), above the paper's 0.0039, so within these bounds no gains reach it.",
        "- Fuzzy-SMC: no gains reproduce the paper's step ISE 0.0017 — the closest point was ISE x 0.002100 at lam 1.25, "
        "k1 3: the search budget (40 runs) ran out before the objective fell below 0.001.",
        "- Gains fitted to Table 4 (step) predict Table 5 (square) within 10 % for: PI (table below).",
    ]
    assert paper.tuning_lines(tuning, {"smc": prediction["smc"]})[-1] == (
        "- Gains fitted to Table 4 (step) predict Table 5 (square) within 10 % for: none (table below).")
    assert paper.tuning_lines(tuning, {})[-1].startswith("- Fuzzy-SMC: ")
    assert paper.tuning_lines({}, prediction) == []
    assert paper.prediction_table(prediction).splitlines() == [
        "| controller | gains fitted to Table 4 | predicted square ISE x | Table 5 printed | predicted / printed |",
        "|---|---|---|---|---|",
        "| PI | kp 12.5, ki 0.1 | 0.009500 | 0.0090 | 1.056 |",
        "| SMC | lam 0.75, k1 1.5 | 0.005000 | 0.0038 | 1.316 |",
        "| Fuzzy-SMC | lam 1.25, k1 3 | — | 0.0018 | — |",
    ]


def _paper_runs(square=(0.0044, 0.0033, 0.0055)):
    step = {"pi": m(0.004, ise_sampled={"x": 0.002}, overshoot_pct={"x": 12.34}, settling_time_s={"x": 1.234}),
            "smc": m(0.003, ise_sampled={"x": 0.001}, overshoot_pct={"x": 0.0}, settling_time_s={"x": 2.0}),
            "fuzzy_smc": m(0.005, ise_sampled={"x": 0.003}, overshoot_pct={"x": None}, settling_time_s={})}
    return {"step": {"kinematic": step},
            "square": {"kinematic": {c: m(v) for c, v in zip(C, square)}}}


ASSUMPTIONS = {
    "step": {"baseline": {"pi": m(0.004), "smc": m(0.003), "fuzzy_smc": m(0.005)},
             "continuous control (no sampling)": {"pi": m(0.00195), "smc": m(0.003), "fuzzy_smc": m(0.001)},
             "v3": {"pi": m(0.003), "smc": m(0.002), "fuzzy_smc": m(0.001)},
             "partial": {"fuzzy_smc": m(1e-6)},
             "with a failure": {"pi": {"failed": "diverged"}, "smc": m(0.003), "fuzzy_smc": m(1e-6)}},
    "square": {"baseline": {"pi": m(0.0044), "smc": m(0.0033), "fuzzy_smc": m(0.0055)},
               "continuous control (no sampling)": {"pi": m(0.002)}, "v3": {"pi": m(0.3), "smc": m(0.2), "fuzzy_smc": m(0.1)},
               "partial": {}, "with a failure": {}},  # the same rows as the step's, as the report runs them
}


def test_the_papers_findings_from_hand_made_numbers():
    """Each sentence of "What the numbers show" from numbers written here: the Fuzzy-SMC's
    rank and its surface's slope, PI's Kp·Ts and the closed form, the closest controller,
    square against step, the assumption rows, overshoot and settling."""
    slope = float(make_surface("skfuzzy")(0.2, 0.0)) / 0.2  # scikit-fuzzy's own surface, not the fast one
    assert slope == pytest.approx(paper.surface_slope(), abs=1e-3)
    s = paper.surface_slope()
    lines = paper.findings(_paper_runs(), ASSUMPTIONS, {"pi": SimpleNamespace(kp=10.0)})
    assert lines == [
        f"- On the step (kinematic, x) Fuzzy-SMC ranks 3 of 3 (SMC < PI < Fuzzy-SMC). Near the origin s_F(e, 0) ≈ "
        f"{s:.3f}·e (s_F(0.2, 0) = {s * 0.2:.4f}) against σ = e for the SMC, so with the same k1, δ its switching term "
        f"k1·σ/(|σ| + δ) is about {1 / s:.1f}× weaker while the error is small.",
        "- PI: Kp·Ts = 1 — deadbeat: the first held command covers the whole step in one period; sampled ISE x 0.004000; "
        "under continuous control 0.001950, against the closed form e0²/(2 Kp) = 0.002000 for Ki = 0. The paper's 0.0080 "
        "is 4.00× the ISE of our samples (0.002000).",
        "- Closest to the paper's step ISE: SMC (0.003000 against 0.0039, 23.1 % off); the others are PI 50 %, "
        "Fuzzy-SMC 194 % off.",
        "- Square against step, ISE x: PI 1.100×, SMC 1.100×, Fuzzy-SMC 1.100× — the square's ISE is mostly the initial "
        "transient (the path starts at the corner (0.2, −0.2) while the effector starts at the origin).",
        "- Assumption rows in which Fuzzy-SMC has the lowest ISE: step: continuous control (no sampling); step: v3; "
        "square: v3. Rows that give the paper's full ranking: step: v3; square: v3.",
        "- The paper says Fuzzy-SMC overshoots less than SMC and settles faster than PI. Step, kinematic plant, x: "
        "overshoot PI 12.3 %, SMC 0.0 %, Fuzzy-SMC — %; 2 % settling time PI 1.23 s, SMC 2.00 s, Fuzzy-SMC — s.",
    ]
    assert "{:.3f}".format(s) == "0.335" and f"{1 / s:.1f}" == "3.0"
    # another PI gain: no deadbeat; no continuous row: no closed form; a square 1.3× the step: no transient clause;
    # no assumption row with all three controllers: none
    other = paper.findings(_paper_runs(square=(0.0052, 0.0033, 0.0055)),
                           {"step": {"x": {"pi": m(0.1)}}, "square": {}}, {"pi": SimpleNamespace(kp=5.0)})
    assert other[1] == ("- PI: Kp·Ts = 0.5; sampled ISE x 0.004000. The paper's 0.0080 is 4.00× the ISE of our samples "
                        "(0.002000).")
    assert other[3] == "- Square against step, ISE x: PI 1.300×, SMC 1.100×, Fuzzy-SMC 1.100×."
    assert other[4] == "- Assumption rows in which Fuzzy-SMC has the lowest ISE: none. Rows that give the paper's full ranking: none."
    first = paper.findings(_paper_runs(), ASSUMPTIONS, {"pi": SimpleNamespace(kp=10.0)})
    assert first == lines  # nothing in them depends on a previous call


def test_rule_table_asymmetries_and_the_surface_dip_by_hand(monkeypatch):
    """An antisymmetric table has none; each broken pair is listed once, (row, column) order,
    with both cells' terms; the dip is the largest gap between s_F along ∫e = 0 and the
    polyline through its values at the seven term peaks."""
    terms = ("NB", "NS", "Z", "PS", "PB")
    neg = dict(zip(terms, reversed(terms)))
    anti = [["NB", "NB", "NS", "Z", "PS"], ["NB", "NS", "Z", "PS", "PS"], ["NS", "Z", "Z", "Z", "PS"],
            ["NS", "NS", "Z", "PS", "PB"], ["NS", "Z", "PS", "PB", "PB"]]
    assert all(neg[anti[r][c]] == anti[4 - r][4 - c] for r in range(5) for c in range(5))
    monkeypatch.setattr(paper, "TERMS", terms)
    monkeypatch.setattr(paper, "RULE_TABLE", anti)
    assert paper.rule_table_asymmetries() == []
    broken = [row[:] for row in anti]
    broken[0][1] = "Z"   # its mirror (4, 3) is PB: −Z = Z ≠ PB
    broken[4][4] = "PS"  # its mirror (0, 0) is NB: −PS = NS ≠ NB
    monkeypatch.setattr(paper, "RULE_TABLE", broken)
    assert paper.rule_table_asymmetries() == [("NB", "NB", "NB", "PB", "PB", "PS"), ("NB", "NS", "Z", "PB", "PS", "PB")]
    broken[2][2] = "PS"  # the centre is its own mirror: −PS ≠ PS, listed once
    assert paper.rule_table_asymmetries()[-1] == ("Z", "Z", "PS", "Z", "Z", "PS")
    monkeypatch.undo()

    f = paper.make_fast_surface()
    n = len(paper.TERMS)
    assert n == 7  # Table 1: NB .. PB
    peaks = np.linspace(-paper.INPUT_RANGE, paper.INPUT_RANGE, n)
    e = np.linspace(-paper.INPUT_RANGE, paper.INPUT_RANGE, 1201)
    fe = f(e, np.zeros_like(e))
    fp = f(peaks, np.zeros_like(peaks))
    gap = 0.0
    for x, v in zip(e, fe):  # the polyline by hand: the segment x lies on
        i = min(int(np.searchsorted(peaks, x, side="right")) - 1, n - 2)
        w = (x - peaks[i]) / (peaks[i + 1] - peaks[i])
        gap = max(gap, abs(v - ((1 - w) * fp[i] + w * fp[i + 1])))
    assert paper.surface_dip() == pytest.approx(gap, rel=1e-12)
    assert gap > 0.01  # the sag is real: max aggregation does not give the straight lines
    (line,) = paper.fuzzy_findings()
    assert f"up to {gap:.4f} along ∫e = 0" in line
    assert "breaks antisymmetry in 1 cell pair(s), (∫e = NB, e = PS) → NS against (∫e = PB, e = NS) → PM" in line


def test_build_report_by_hand():
    """The report's header from Table 3 and the baseline config, Tables 4 and 5 with the
    sentence on each table's printed Δ (Table 5's Δ1 does not follow from its own ISE), and
    the optional sections only where their results were given."""
    runs = {t: {"kinematic": {c: m(v, ise_sampled={"x": v, "y": v}, overshoot_pct={"x": 1.0}, settling_time_s={"x": 1.0})
                              for c, v in zip(C, vals)},
                "physics": {c: m(2 * v) for c, v in zip(C, vals)}}
            for t, vals in (("step", (0.004, 0.003, 0.005)), ("square", (0.0044, 0.0033, 0.0055)))}
    gains = {"pi": SimpleNamespace(kp=10.0)}
    text = paper.build_report(runs, ASSUMPTIONS, {}, {}, {}, gains, "FIGURES", duration=7.0)
    assert text.startswith("# Reproducing the paper: PI, SMC and Fuzzy-SMC on the planar 4-cable robot\n\n"
                           "Gains: the paper's Table 3 (kp 10, ki 0.08, lam 0.5, k1 1, delta 0.1). Controller sampled every "
                           "Ts = 0.1 s with a zero-order hold, ∫e by forward Euler, 7 s per test, ISE = ∫e² dt")
    assert "Table 4: its printed Δ values follow from its own ISE values." in text
    assert ("Table 5: printed Δ1 = 78.57 does not follow from its own ISE values, which give 71.43." in text)
    heads = [line for line in text.splitlines() if line.startswith("## ")]
    assert heads == ["## Table 4: step change reference (0, 0) → (0.2, −0.2)", "## Table 5: square, side 0.4 m, one "
                     "counter-clockwise lap", "## Does the paper's ranking hold with its Table 3 gains?",
                     "## What the numbers show", "## Assumption study (kinematic plant, ISE of x)"]
    assert text.index(paper.tables_side_by_side("step", runs["step"])) < text.index(
        paper.tables_side_by_side("square", runs["square"]))
    for block in (*paper.verdict(runs), *paper.findings(runs, ASSUMPTIONS, gains), paper.sampled_row(runs),
                  paper.assumption_table(ASSUMPTIONS), *paper.fuzzy_findings()):
        assert block in text
    assert text.endswith("\nFIGURES\n")

    tuning = {"pi": {"reproduce": {"best_value": 0.5, "best": {"kp": 12.5}, "ise_x": 0.0081, "evaluations": 7},
                     "minimise": {"best_value": 0.0012, "best": {"kp": 40.0}, "evaluations": 9}},
              "smc": {"reproduce": {"best_value": 1e-4, "best": {"lam": 2.0}, "ise_x": None, "evaluations": 3},
                      "minimise": {"best_value": 0.002, "best": {"lam": 3.0}, "evaluations": 4}}}
    prediction = {"pi": {"gains": {"kp": 12.5}, "ise_x": 0.009}}
    sweep = {"kv": [(v, c, {"ise_kinematic": {"x": 0.001}, "ise_physics": {"x": 0.002}, "max_deviation": 0.001,
                            "rms_deviation": 0.001 / v, "slack_fraction": 0.0}) for v in (1.0, 2.0) for c in C]}
    poles = [Poles("pi", 0, 0.1, 10.0, 0.0, (0.5 + 0j,))]
    full = paper.build_report(runs, ASSUMPTIONS, sweep, tuning, prediction, gains, "FIGURES", poles=poles)
    heads = [line for line in full.splitlines() if line.startswith("#")]
    assert paper.poles_markdown(poles) in full and paper.poles_findings(poles)[0] in full
    assert heads[6:] == ["## Linear analysis (sampled kinematic plant, per axis)",
                         "## Gain tuning (step test, kinematic plant)", "### Gains fitted to Table 4 predict Table 5",
                         "## Kinematic vs physics"]
    assert "| PI | kp 40 | 0.001200 | 9 | kp 12.5 (not matched) | 0.008100 | 0.0080 | 7 |" in full
    assert "| SMC | lam 3 | 0.002000 | 4 | lam 2 |  | 0.0039 | 3 |" in full
    assert paper.prediction_table(prediction) in full and paper.sweep_table(sweep) in full
    assert "- Gains fitted to Table 4 (step) predict Table 5 (square) within 10 % for: PI (table below)." in full
    for line in paper.sweep_findings(sweep):
        assert line in full
    assert "110 s per test" in full and full.endswith("![sweep](sweep.png)\n\nFIGURES\n")
    # the prose is not computed: the whole page is compared with the one read by eye (tests/data)
    assert full == (Path(__file__).parent / "data" / "paper_report_by_hand.md").read_text()


def test_a_printed_delta_off_by_more_than_a_hundredth_is_named(monkeypatch):
    """Table 4's printed Δ1 set to 78.00 (its ISE give 78.57): the report names it; 129.89
    against the 129.90 its ISE give is within the table's rounding and is not named."""
    monkeypatch.setattr(paper, "PAPER_DELTA", {**paper.PAPER_DELTA, "step": (78.0, 129.89)})
    runs = {t: {p: {c: m(0.001, ise_sampled={"x": 0.001, "y": 0.001}) for c in C} for p in ("kinematic", "physics")}
            for t in paper.TESTS}
    text = paper.build_report(runs, ASSUMPTIONS, {}, {}, {}, {"pi": SimpleNamespace(kp=10.0)}, "")
    assert "Table 4: printed Δ1 = 78.00 does not follow from its own ISE values, which give 78.57." in text
    assert "Δ2 = 129.89" not in text
    monkeypatch.setattr(paper, "PAPER_DELTA", {**paper.PAPER_DELTA, "step": (78.0, 130.5)})
    tuning = {"pi": {"reproduce": {"best_value": paper.MATCH, "best": {"kp": 12.5, "ki": 0.1}, "ise_x": 0.0081,
                                   "evaluations": 7},
                     "minimise": {"best_value": 0.0012, "best": {"kp": 40.0, "ki": 0.5}, "evaluations": 9}}}
    text = paper.build_report(runs, ASSUMPTIONS, {}, tuning, {}, {"pi": SimpleNamespace(kp=10.0)}, "")
    assert ("Table 4: printed Δ1 = 78.00 does not follow from its own ISE values, which give 78.57; printed Δ2 = 130.50 "
            "does not follow from its own ISE values, which give 129.90.") in text
    assert "| PI | kp 40, ki 0.5 | 0.001200 | 9 | kp 12.5, ki 0.1 (not matched) | 0.008100 | 0.0080 | 7 |" in text


def test_the_reports_comparisons_at_their_edges(monkeypatch):
    """Where each comparison tips: a search objective of exactly MATCH is not a match, a
    lowest ISE equal to the paper's is not "above" it; deviations that stay equal do not
    "fall throughout"; two hits are listed with a comma; the slack range from its own
    minimum; without pretension the slack sentence says the servos hold none; a broken pair
    in Table 1's middle row is listed once; the physics step in ms to three digits."""
    rep = lambda v, ise=0.0085: {"best_value": v, "best": {"kp": 1.0}, "ise_x": ise, "evaluations": 5}  # noqa: E731
    tuning = {"pi": {"reproduce": rep(paper.MATCH), "minimise": {"best_value": 0.02, "best": {"kp": 2.0}, "evaluations": 5}},
              "smc": {"reproduce": rep(0.5), "minimise": {"best_value": 2 * 0.0039, "best": {"lam": 1.0}, "evaluations": 5}}}
    lines = paper.tuning_lines(tuning, {"pi": {"ise_x": 0.0095}, "smc": {"ise_x": 0.005}, "fuzzy_smc": {"ise_x": 0.0018}})
    assert lines[0].startswith("- PI: no gains reproduce the paper's step ISE 0.0080 — the lowest ISE the search found "
                               "for it is 0.010000 per axis")
    assert "the closest point was ISE x 0.008500 at kp 1: the search budget (5 runs) ran out" in lines[1]
    assert lines[2].endswith("within 10 % for: PI, Fuzzy-SMC (table below).")
    m_ = lambda d, s: {"rms_deviation": d, "slack_fraction": s}  # noqa: E731
    sweep = {"mass": [(v, c, m_(d, s)) for v, d, s in ((0.02, 0.002, 0.01), (0.1, 0.002, 0.02), (0.5, 0.001, 0.03))
                      for c in paper.CONTROLLERS]}
    text, slack = paper.sweep_findings(sweep)
    one = "RMS deviation 2.000 → 1.000 mm from 0.02 to 0.5, smallest at 0.5"
    assert text == f"- PI, mass: {one}; SMC, mass: {one}; Fuzzy-SMC, mass: {one}."
    assert slack == ("- Slack: a cable is slack during 1.00–3.00 % of these physics runs (with the tension distribution "
                     "keeping t_min = 0.5 N by closed_form; the kinematic model has no tension at all).")
    real = paper.base_config
    monkeypatch.setattr(paper, "base_config", lambda kind, *a, **k: real(kind, *a, **k).with_physics(pretension=0.0))
    assert paper.sweep_findings(sweep)[1].endswith("(pure velocity servos hold no pretension; the kinematic model has "
                                                   "no tension at all).")
    monkeypatch.undo()
    terms = ("NB", "NS", "Z", "PS", "PB")
    table = [["NB", "NB", "NS", "Z", "PS"], ["NB", "NS", "Z", "PS", "PS"], ["NS", "PS", "Z", "Z", "PS"],
             ["NS", "NS", "Z", "PS", "PB"], ["NS", "Z", "PS", "PB", "PB"]]  # (2, 1) is PS, its mirror (2, 3) Z
    monkeypatch.setattr(paper, "TERMS", terms)
    monkeypatch.setattr(paper, "RULE_TABLE", table)
    assert paper.rule_table_asymmetries() == [("Z", "NS", "PS", "Z", "PS", "Z")]
    monkeypatch.undo()
    entry = {"ise_kinematic": {"x": 0.001}, "ise_physics": {"x": 0.001}, "physics_step": 0.00999, "max_deviation": 0.0,
             "rms_deviation": 0.0, "slack_fraction": 0.0}
    assert "| kv | 1 | PI | 9.99 |" in paper.sweep_table({"kv": [(1.0, "pi", entry)]})


def test_findings_without_a_step_index_and_the_fuzzy_finding_either_way(monkeypatch):
    """A controller whose metrics lack overshoot or settling reads "—"; Table 1 found
    antisymmetric says so, and several broken pairs are listed with semicolons."""
    runs = _paper_runs()
    for key in ("overshoot_pct", "settling_time_s"):
        runs["step"]["kinematic"]["fuzzy_smc"].pop(key, None)
    last = paper.findings(runs, ASSUMPTIONS, {"pi": SimpleNamespace(kp=10.0)})[-1]
    assert last.endswith("overshoot PI 12.3 %, SMC 0.0 %, Fuzzy-SMC — %; 2 % settling time PI 1.23 s, SMC 2.00 s, "
                         "Fuzzy-SMC — s.")
    dip = f"{paper.surface_dip():.4f}"
    monkeypatch.setattr(paper, "rule_table_asymmetries", lambda: [])
    assert paper.fuzzy_findings() == [f"Finding on the fuzzy system itself: Table 1 is antisymmetric; with max aggregation "
                                      f"the centroid surface departs from the lines through its peak values by up to "
                                      f"{dip} along ∫e = 0."]
    monkeypatch.setattr(paper, "rule_table_asymmetries", lambda: [("NB", "PS", "NS", "PB", "NS", "PM"),
                                                                  ("Z", "Z", "PS", "Z", "Z", "PS")])
    assert paper.fuzzy_findings()[0].startswith(
        "Finding on the fuzzy system itself: Table 1 breaks antisymmetry in 2 cell pair(s), (∫e = NB, e = PS) → NS "
        "against (∫e = PB, e = NS) → PM; (∫e = Z, e = Z) → PS against (∫e = Z, e = Z) → PS, so s_F(−e, −∫e) = "
        "−s_F(e, ∫e) fails where those cells fire; with max aggregation")
