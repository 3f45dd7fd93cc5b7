import json
import re

import numpy as np
import pytest

import cddr_mj
from cddr_mj.cli.run import main
from cddr_mj.sim.simulation import simulate_continuous
from cddr_mj.studies.tune import minimise, tune


def quadratic(x):
    return float((x[0] - 3.0) ** 2 + 10.0 * (x[1] - 0.5) ** 2 + 1.0)


def test_tuner_finds_a_known_minimum():
    r = minimise(quadratic, ("a", "b"), [(0.0, 10.0), (0.0, 2.0)], fixed=(8.0, 1.5), grid=5, max_evals=200)
    assert r.best["a"] == pytest.approx(3.0, abs=1e-3)
    assert r.best["b"] == pytest.approx(0.5, abs=1e-3)
    assert r.best_value == pytest.approx(1.0, abs=1e-6)
    assert len(r.grid_values) == 5 and len(r.grid_values[0]) == 5
    assert r.evaluations > 25


def test_tuner_respects_bounds():
    r = minimise(quadratic, ("a", "b"), [(5.0, 10.0), (0.0, 2.0)], grid=3, max_evals=100)
    assert r.best["a"] == pytest.approx(5.0, abs=1e-3)


def test_continuous_pi_has_the_closed_form_ise():
    """Continuous PI with Ki = 0 on the kinematic model: e = e0 exp(-Kp t), ISE = e0^2 / (2 Kp)."""
    for kp in (2.0, 10.0):
        cfg = cddr_mj.config("step", duration=10.0, kp=kp, ki=0.0, enabled=False)
        tr = simulate_continuous(cfg, "pi")
        ise = np.trapezoid(tr.error_dense**2, tr.t_dense, axis=0)
        np.testing.assert_allclose(ise, 0.2**2 / (2 * kp), rtol=2e-4)


def test_tuning_a_real_run_is_deterministic():
    cfg = cddr_mj.config("step", duration=1.0, controllers=("pi",), plants=("kinematic",), enabled=False, figures=False)
    a = tune(cfg, "pi", "kinematic", ("kp", "ki"), grid=3, max_evals=6)
    b = tune(cfg, "pi", "kinematic", ("kp", "ki"), grid=3, max_evals=6)
    assert a == b
    assert a.best_value <= min(min(row) for row in a.grid_values)  # never worse than its grid
    assert 9 <= a.evaluations <= 9 + 6 + 1


def test_paper_report_numbers_equal_metrics(tmp_path):
    assert main(["paper", "--duration", "3", "--tune-evals", "0", "--no-figures", "--quiet", "--out", str(tmp_path)]) == 0
    (d,) = [p for p in tmp_path.iterdir() if not p.name.startswith(".")]
    report = (d / "report.md").read_text()
    m = json.loads((d / "metrics.json").read_text())
    for test, title in (("step", "Table 4"), ("square", "Table 5")):
        runs = m["tests"][test]["runs"]
        section = report[report.index(f"## {title}"):]
        for plant, key, label in (("kinematic", "ise", "ours, kinematic, ∫e² dt"),
                                  ("kinematic", "ise_sampled", "ours, kinematic, Ts·Σe²"),
                                  ("physics", "ise", "ours, physics, ∫e² dt")):
            for axis in ("x", "y"):
                row = re.search(rf"\| {re.escape(label)} \| {axis.upper()} \| ([^|]+) \| ([^|]+) \| ([^|]+) \|", section)
                assert row, (test, label, axis)
                got = [float(v) for v in row.groups()]
                want = [runs[plant][c][key][axis] for c in ("pi", "smc", "fuzzy_smc")]
                np.testing.assert_allclose(got, want, atol=5e-7)
    assert "71.43" in report  # Table 5's Δ1 recomputed from its own ISE values
    assert "the paper's ranking" in report
    assert (d / "sweep.png").stat().st_size > 0


def test_continuous_pi_record_against_its_closed_form():
    """Continuous PI (Ki > 0) on a step: e'' + Kp e' + Ki e = 0, e(0) = e0, e'(0) = -Kp e0;
    every field of the record from the closed form, written here."""
    from cddr_mj.model.config import PAPER_ANCHORS

    kp, ki, e0 = 2.0, 0.5, np.array([0.1, -0.05])
    cfg = cddr_mj.config("step", duration=3.0, target=tuple(e0), kp=kp, ki=ki, enabled=False)
    tr = simulate_continuous(cfg, "pi")
    r1, r2 = (-kp + np.sqrt(kp * kp - 4 * ki)) / 2, (-kp - np.sqrt(kp * kp - 4 * ki)) / 2
    c1 = (-kp - r2) / (r1 - r2)  # e = e0 (c1 exp(r1 t) + c2 exp(r2 t)), c1 + c2 = 1, c1 r1 + c2 r2 = -kp
    c2 = 1 - c1

    def e(t):
        return e0 * (c1 * np.exp(r1 * t) + c2 * np.exp(r2 * t))[:, None]

    def ie(t):
        return e0 * (c1 / r1 * (np.exp(r1 * t) - 1) + c2 / r2 * (np.exp(r2 * t) - 1))[:, None]

    td = np.arange(3001) * 0.001
    np.testing.assert_allclose(tr.t_dense, td, atol=1e-12)
    np.testing.assert_allclose(tr.error_dense, e(td), atol=2e-6)
    np.testing.assert_allclose(tr.position_dense, e0 - e(td), atol=2e-6)
    np.testing.assert_allclose(tr.reference_dense, np.broadcast_to(e0, (3001, 2)))
    ts = np.arange(30) * 0.1
    np.testing.assert_allclose(tr.t, ts, atol=1e-12)
    np.testing.assert_allclose(tr.error, e(ts), atol=2e-6)
    np.testing.assert_allclose(tr.position, e0 - e(ts), atol=2e-6)
    np.testing.assert_allclose(tr.reference, np.broadcast_to(e0, (30, 2)))
    np.testing.assert_allclose(tr.reference_rate, 0.0)
    np.testing.assert_allclose(tr.integral, ie(ts), atol=2e-6)
    v = kp * e(ts) + ki * ie(ts)
    np.testing.assert_allclose(tr.command, v, atol=1e-5)
    a = np.array(PAPER_ANCHORS)
    p = e0 - e(ts)
    u = (p[:, None, :] - a) / np.linalg.norm(p[:, None, :] - a, axis=2, keepdims=True)  # anchor -> effector
    np.testing.assert_allclose(tr.rates_cmd, np.einsum("kij,kj->ki", u, v), atol=1e-5)
    np.testing.assert_allclose(tr.lengths_dense, np.linalg.norm((e0 - e(td))[:, None, :] - a, axis=2), atol=2e-6)
    assert tr.tension_dense is None and tr.controller == "pi" and tr.ts == tr.dt == 0.001


def test_continuous_square_has_no_error_jump_at_the_corners():
    # the reference's knots bound the integration pieces: the error stays continuous there
    cfg = cddr_mj.config("square", duration=12.0, enabled=False)
    tr = simulate_continuous(cfg, "smc")
    jumps = np.abs(np.diff(tr.error_dense, axis=0)).max()
    assert jumps < 1e-3  # < 1 mm per ms: Pd_dot jumps, Pd and P do not
    # and the run follows the square: late errors small against the 0.4 m sides
    assert np.abs(tr.error_dense[tr.t_dense > 5]).max() < 0.05


def _pi_square_exact(kp, ki, p0, knots, corners, dt, m):
    """Continuous PI on a piecewise-linear reference, per axis: x = (p, ∫e, pd, pd_dot) obeys
    x' = A x between the knots (pd_dot jumps at them); stepped with expm(A dt), written here."""
    from scipy.linalg import expm

    a = np.array([[-kp, ki, kp, 0.0], [-1.0, 0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 1.0], [0.0, 0.0, 0.0, 0.0]])
    phi = expm(a * dt)
    slopes = np.diff(corners, axis=0) / np.diff(knots)[:, None]
    out = np.zeros((m, 2, 4))
    x = np.stack([p0, np.zeros(2), corners[0], slopes[0]], axis=1)  # (2 axes, 4)
    out[0] = x
    for j in range(1, m):
        x = x @ phi.T
        piece = min(int(np.searchsorted(knots, j * dt + 1e-9, side="right")) - 1, len(slopes) - 1)
        x[:, 3] = slopes[piece]  # the slope of the piece that starts here (pd itself is continuous)
        out[j] = x
    return out


@pytest.mark.parametrize("duration", [2.0, 1.2])  # corners on the grid; one corner 1e-16 s before its grid point
def test_continuous_pi_square_against_its_exact_solution(duration):
    """A square from an off-reference start in a 0.9 x 0.6 m frame, loose and default solver
    tolerances: the record against the matrix-exponential solution, every dense field."""
    kp, ki = 2.0, 0.5
    m, n = int(round(duration * 1000)) + 1, int(round(duration * 10))
    anchors = ((-0.45, -0.3), (0.45, -0.3), (0.45, 0.3), (-0.45, 0.3))
    kw = dict(duration=duration, side=0.2, center=(0.02, 0.01), start=(0.05, -0.02), kp=kp, ki=ki, anchors=anchors,
              enabled=False)
    tr = simulate_continuous(cddr_mj.config("square", **kw), "pi")
    corners = np.array([(0.12, -0.09), (0.12, 0.11), (-0.08, 0.11), (-0.08, -0.09), (0.12, -0.09)])
    x = _pi_square_exact(kp, ki, np.array([0.05, -0.02]), np.linspace(0.0, duration, 5), corners, 0.001, m)
    p, integ, pd, pd_dot = x[..., 0], x[..., 1], x[..., 2], x[..., 3]
    assert tr.plant == "kinematic (continuous control)" and tr.controller == "pi"
    # 2e-12 m here; 2e-10 m if one integrated through the corners instead of up to each
    np.testing.assert_allclose(tr.position_dense, p, atol=2e-11)
    np.testing.assert_allclose(tr.reference_dense, pd, atol=1e-12)
    np.testing.assert_allclose(tr.position, p[::100][:n], atol=2e-11)
    np.testing.assert_allclose(tr.integral, integ[::100][:n], atol=2e-11)
    np.testing.assert_allclose(tr.reference_rate, pd_dot[::100][:n], atol=1e-12)
    v = kp * (pd - p) + ki * integ
    np.testing.assert_allclose(tr.command, v[::100][:n], atol=1e-10)
    a = np.array(anchors)
    u = (p[:, None, :] - a) / np.linalg.norm(p[:, None, :] - a, axis=2, keepdims=True)  # anchor -> effector
    np.testing.assert_allclose(tr.rates_dense, np.einsum("kij,kj->ki", u, v), atol=1e-10)
    np.testing.assert_allclose(tr.rates_cmd, np.einsum("kij,kj->ki", u, v)[::100][:n], atol=1e-10)
    np.testing.assert_allclose(tr.lengths_dense, np.linalg.norm(p[:, None, :] - a, axis=2), atol=2e-11)
    # the kinematic plant's tolerances are the solver's: loose ones are visibly less exact
    loose = simulate_continuous(cddr_mj.config("square", **kw, params={"kinematic": {"rtol": 1e-3, "atol": 1e-3}}), "pi")
    assert np.abs(loose.position_dense - p).max() > 1e-7  # (1e-6 m; the default tolerances: 2e-12 m)
    # a run without the kinematic plant still integrates at its default tolerances
    alone = simulate_continuous(cddr_mj.config("square", **kw, plants=("physics",)), "pi")
    np.testing.assert_array_equal(alone.position_dense, tr.position_dense)


def test_continuous_control_of_a_reference_without_knots():
    """examples/circle.py has no knots_t: one piece, the record follows its reference."""
    from pathlib import Path

    from cddr_mj.core.registry import references as reg

    entries, specs = dict(reg._entries), dict(reg._specs)
    try:
        spec = f"{Path(__file__).parent.parent / 'examples' / 'circle.py'}:Circle"
        cfg = cddr_mj.config(spec, duration=2.0, start=(0.1, 0.0), kp=5.0, enabled=False)
        tr = simulate_continuous(cfg, "pi")
    finally:
        reg._entries.clear()
        reg._entries.update(entries)
        reg._specs.clear()
        reg._specs.update(specs)
    pd = np.c_[0.1 * np.cos(2 * np.pi * tr.t_dense / 20.0), 0.1 * np.sin(2 * np.pi * tr.t_dense / 20.0)]
    np.testing.assert_allclose(tr.reference_dense, pd, rtol=0, atol=1e-15)
    assert np.abs(tr.error_dense).max() < 0.01 and tr.error_dense[0].tolist() == [0.0, 0.0]


def test_the_papers_verdict_and_sweep_findings_from_hand_made_numbers():
    """The ranking sentence names the order of the numbers it is given, and says whether the
    paper's (Fuzzy-SMC < SMC < PI) holds; the sweep sentence reports the first and last RMS
    deviation, whether it falls throughout or where it is smallest, and the slack range."""
    from cddr_mj.studies.paper import sweep_findings, verdict

    def ise(pi, smc, fz):
        return {"pi": {"ise": {"x": pi, "y": pi}}, "smc": {"ise": {"x": smc, "y": smc}},
                "fuzzy_smc": {"ise": {"x": fz, "y": fz}}}

    lines = verdict({"step": {"kinematic": ise(3.0, 2.0, 1.0), "physics": ise(1.0, 2.0, 3.0)}})
    assert lines[0] == "- step, kinematic plant, X: Fuzzy-SMC < SMC < PI — the paper's ranking (Fuzzy-SMC < SMC < PI) holds."
    assert lines[2].startswith("- step, physics plant, X: PI < SMC < Fuzzy-SMC") and lines[2].endswith("does NOT hold.")
    m = lambda d, s: {"rms_deviation": d, "slack_fraction": s}  # noqa: E731
    sweep = {"kv": [(25.0, c, m(0.004, 0.0)) for c in ("pi", "smc", "fuzzy_smc")]
             + [(100.0, c, m(0.002, 0.01)) for c in ("pi", "smc", "fuzzy_smc")]
             + [(1000.0, "pi", m(0.003, 0.02)), (1000.0, "smc", m(0.001, 0.0)), (1000.0, "fuzzy_smc", m(0.001, 0.0))]}
    text, slack = sweep_findings(sweep)
    assert "PI, kv: RMS deviation 4.000 → 3.000 mm from 25 to 1000, smallest at 100" in text
    assert "SMC, kv: RMS deviation 4.000 → 1.000 mm from 25 to 1000, falling throughout" in text
    assert slack.startswith("- Slack: a cable is slack during 0.00–2.00 % of these physics runs")
