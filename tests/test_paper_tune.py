import json
import re

import numpy as np
import pytest

import cddr_mj
from cddr_mj.run import main
from cddr_mj.simulation import simulate_continuous
from cddr_mj.tune import minimise, tune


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
