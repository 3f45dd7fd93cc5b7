"""The study report's statistics from hand-made tables, each against a computation written
here: the percentile bootstrap as a loop of single draws with the documented seeds, the
permutation p-value where its count is known exactly, the finding sentence word for word."""

import json

import numpy as np
import pandas as pd
import pytest
from scipy import stats as sps

from cddr_mj.studies import study


def boot_by_hand(values, stat, seed, resamples=study.BOOTSTRAP, level=study.LEVEL):
    """The percentile bootstrap, one index at a time from default_rng(seed), and its two
    quantiles by linear interpolation between order statistics."""
    v = [float(x) for x in values]
    rng = np.random.default_rng(seed)
    boot = sorted(float(stat(np.array([v[int(rng.integers(0, len(v)))] for _ in v]))) for _ in range(resamples))

    def quantile(q):
        h = q * (resamples - 1)
        i = int(np.floor(h))
        return boot[i] if i + 1 >= resamples else boot[i] + (h - i) * (boot[i + 1] - boot[i])

    a = (1 - level) / 2
    return quantile(a), quantile(1 - a)


def test_bootstrap_ci_by_hand():
    v = [0.0, 1.0, 4.0, 9.0, 16.0, 25.0]
    got = study.bootstrap_ci(v, np.median)
    assert got == pytest.approx(boot_by_hand(v, np.median, 0), rel=1e-12)  # seed 0 unless told
    assert study.bootstrap_ci(v, np.median, seed=[2, 95]) == pytest.approx(boot_by_hand(v, np.median, [2, 95]), rel=1e-12)
    assert study.bootstrap_ci(v, np.median, seed=1) != got and study.bootstrap_ci(v, np.median) == got
    assert study.bootstrap_ci(v, np.mean, resamples=50, level=0.8) == pytest.approx(
        boot_by_hand(v, np.mean, 0, resamples=50, level=0.8), rel=1e-12)
    lo, hi = study.bootstrap_ci([1.0, 3.0], np.mean)  # two values: an interval already
    assert (lo, hi) == pytest.approx(boot_by_hand([1.0, 3.0], np.mean, 0)) and lo == 1.0 and hi == 3.0
    assert all(np.isnan(study.bootstrap_ci([2.0], np.mean))) and all(np.isnan(study.bootstrap_ci([], np.mean)))
    # what the interval means: the mean of 0..9 resampled, 95 % ≈ mean ± 1.96 σ/√n (σ the population's)
    lo, hi = study.bootstrap_ci(np.arange(10.0), np.mean, resamples=20000)
    half = 1.96 * np.std(np.arange(10.0)) / np.sqrt(10)
    assert lo == pytest.approx(4.5 - half, abs=0.12) and hi == pytest.approx(4.5 + half, abs=0.12)


def rows(groups):
    """A table of ok rows: {(scenario, plant, controller): [ise per sample]}."""
    out = []
    for (sc, pl, c), ises in groups.items():
        out += [{"sample": i, "scenario": sc, "plant": pl, "controller": c, "status": "ok", "ise": v,
                 "max_deviation": 10 * v, "tension_min": (np.nan if pl == "kinematic" else -v)} for i, v in enumerate(ises)]
    return out


def test_summary_by_hand():
    """Groups in sorted order whatever the table's order, failed rows left out, mean / p5 /
    p50 / p95 by numpy's linear percentile (1..5: 3, 1.2, 3, 4.8), the intervals of p50 and p95
    the bootstrap of each group with seed [its index, q]."""
    table = rows({("step", "physics", "smc"): [5.0, 1.0, 4.0, 2.0, 3.0],
                  ("square", "kinematic", "pi"): [0.5, 0.25, 1.0],
                  ("step", "kinematic", "pi"): [2.0, 4.0, 6.0, 8.0]})
    table.append({"sample": 9, "scenario": "step", "plant": "physics", "controller": "smc", "status": "failed",
                  "ise": 100.0, "max_deviation": 1.0, "tension_min": 0.0})
    s = study.summary(pd.DataFrame(table))
    assert list(zip(s.scenario, s.plant, s.controller)) == [("square", "kinematic", "pi"), ("step", "kinematic", "pi"),
                                                          ("step", "physics", "smc")]
    assert s.runs.tolist() == [3, 4, 5]
    smc = s.iloc[2]
    assert (smc.ise_mean, smc.ise_p5, smc.ise_p50, smc.ise_p95) == pytest.approx((3.0, 1.2, 3.0, 4.8))
    assert (smc.max_deviation_p5, smc.max_deviation_p95) == pytest.approx((12.0, 48.0))
    assert (smc.tension_min_mean, smc.tension_min_p5) == pytest.approx((-3.0, -4.8))
    assert np.isnan(s.iloc[0].tension_min_p50)  # the kinematic plant has no tension
    assert s.iloc[1].ise_p5 == pytest.approx(2.3) and s.iloc[0].ise_p95 == pytest.approx(0.95)
    for k, (_, g) in enumerate(s.iterrows()):
        key = (g.scenario, g.plant, g.controller)
        v = [r["ise"] for r in table if (r["scenario"], r["plant"], r["controller"]) == key and r["status"] == "ok"]
        for q in (50, 95):
            want = boot_by_hand(v, lambda a, q=q: np.percentile(a, q), [k, q])
            assert (g[f"ise_p{q}_lo"], g[f"ise_p{q}_hi"]) == pytest.approx(want, rel=1e-12), (key, q)


def test_rank_first_by_hand():
    """P(first) per (scenario, plant) in sorted order: the share of samples a controller has
    the lowest ISE (a tie goes to the first column), over the samples every controller
    completed; its interval the bootstrap of the 0/1 wins with seed [column, row index]."""
    table = rows({("step", "physics", "pi"): [1.0, 5.0, 1.0, 2.0, 9.0], ("step", "physics", "smc"): [2.0, 1.0, 1.0, 3.0, 1.0],
                  ("square", "physics", "pi"): [1.0, 1.0, 1.0], ("square", "physics", "smc"): [2.0, 2.0, 0.5]})
    table[4]["status"] = "failed"  # step, pi, sample 4: that sample is left out
    r = study.rank_first(pd.DataFrame(table))
    assert list(zip(r.scenario, r.controller)) == [("square", "pi"), ("square", "smc"), ("step", "pi"), ("step", "smc")]
    assert r.p_first.tolist() == pytest.approx([2 / 3, 1 / 3, 3 / 4, 1 / 4]) and r.samples.tolist() == [3, 3, 4, 4]
    wins = {("square", "pi"): [1, 1, 0], ("square", "smc"): [0, 0, 1], ("step", "pi"): [1, 0, 1, 1],
            ("step", "smc"): [0, 1, 0, 0]}
    for i, x in enumerate(r.itertuples()):
        want = boot_by_hand(wins[(x.scenario, x.controller)], np.mean, [i % 2, i])
        assert (x.p_first_lo, x.p_first_hi) == pytest.approx(want, rel=1e-12)


def test_spearman_permutation_by_hand():
    """ρ is Spearman's (scipy's, ties included); p = (1 + #{|ρ*| >= |ρ|}) / (1 + permutations):
    exactly 1/(1 + permutations) for a monotone pair of 12 (a shuffle ties it with chance
    2/12!), exactly 1 for two points (every shuffle ties it), (nan, 1) for a constant."""
    x = np.arange(12.0)
    assert study.spearman_permutation(x, x ** 3) == (pytest.approx(1.0), 1 / 1000)
    assert study.spearman_permutation(x, -x, permutations=99) == (pytest.approx(-1.0), 1 / 100)
    assert study.spearman_permutation(np.array([1.0, 2.0]), np.array([3.0, 4.0]), permutations=9) == (pytest.approx(1.0), 1.0)
    rho, p = study.spearman_permutation(np.ones(5), np.arange(5.0))
    assert np.isnan(rho) and p == 1.0
    rng = np.random.default_rng(7)
    a, b = rng.normal(size=30), rng.normal(size=30)
    b[:10] = a[:10]
    a[3] = a[4]  # a tie
    rho, p = study.spearman_permutation(a, b)
    assert rho == pytest.approx(sps.spearmanr(a, b).statistic, rel=1e-12)
    assert (rho, p) == study.spearman_permutation(a, b, seed=0) and p != study.spearman_permutation(a, b, seed=1)[1]
    assert p == pytest.approx(sps.permutation_test((a,), lambda s: sps.spearmanr(s, b).statistic,
                                                   permutation_type="pairings", n_resamples=4000,
                                                   random_state=1).pvalue, abs=0.03)


def test_drivers_keep_only_parameters_that_vary_and_a_plant_uses():
    """A parameter enters where it and the ISE both vary (two distinct values are enough) and
    the table has it; a plant the registry does not know (an old table's) counts as having
    forces; groups in sorted order."""
    table = []
    for pl in ("zzz_old", "kinematic", "physics"):
        for i, (mass, kv, ise) in enumerate(((0.1, 50.0, 1.0), (0.2, 50.0, 2.0), (0.3, 50.0, 1.0), (0.4, 50.0, 2.0))):
            table.append({"scenario": "step", "plant": pl, "controller": "pi", "status": "ok", "applied.mass": mass,
                          "applied.kv": kv, "applied.delay": i % 2, "ise": ise if pl != "physics" else 1.0})
    dr = study.drivers(pd.DataFrame(table), ["applied.mass", "applied.kv", "applied.delay", "applied.absent"])
    assert list(zip(dr.plant, dr.parameter)) == [("kinematic", "applied.delay"), ("zzz_old", "applied.mass"),
                                                 ("zzz_old", "applied.delay")]
    old = dr[dr.plant == "zzz_old"].set_index("parameter")
    assert old.loc["applied.delay", "spearman_ise"] == pytest.approx(1.0)
    assert old.loc["applied.mass", "spearman_ise"] == pytest.approx(sps.spearmanr([0.1, 0.2, 0.3, 0.4], [1, 2, 1, 2]).statistic)
    assert old.samples.tolist() == [4, 4]


def test_p95_finding_by_hand():
    """Named only where the best's interval lies strictly below every other's; otherwise the
    samples that would settle it, n·(w/gap)² with w the two half-widths summed (40·(0.75/0.25)²
    = 360); a tie or an interval that is not finite asks for more samples."""

    def g(*rows_):
        return pd.DataFrame([{"scenario": "step", "plant": "physics", "controller": c, "runs": 40, "ise_p95": p,
                              "ise_p95_lo": lo, "ise_p95_hi": hi} for c, p, lo, hi in rows_])

    lab = str.upper
    assert study.p95_finding(g(("smc", 2.0, 1.5, 2.5), ("pi", 1.0, 0.5, 1.25), ("fz", 3.0, 2.6, 3.5)), lab) == (
        "step, physics: lowest p95 ISE PI (1, 95 % interval [0.5, 1.25]), below every other controller's interval.")
    assert study.p95_finding(g(("smc", 1.25, 0.75, 1.75), ("pi", 1.0, 0.75, 1.25)), lab) == (
        "step, physics: the sample is too small to name the lowest p95 ISE: PI 1 [0.75, 1.25] and SMC 1.25 "
        "[0.75, 1.75] overlap; about 360 samples would settle it.")
    touching = study.p95_finding(g(("smc", 2.0, 1.25, 2.5), ("pi", 1.0, 0.75, 1.25)), lab)
    assert "too small" in touching and "about 31 samples" in touching  # touching is not below: 40·((0.25 + 0.625)/1)²
    tie = study.p95_finding(g(("smc", 1.0, 0.5, 1.5), ("pi", 1.0, 0.75, 1.25)), lab)
    assert tie.endswith("overlap; more samples would settle it.")
    one_run = study.p95_finding(g(("smc", 2.0, np.nan, np.nan), ("pi", 1.0, np.nan, np.nan)), lab)
    assert one_run.endswith("PI 1 [nan, nan] and SMC 2 [nan, nan] overlap; more samples would settle it.")
    assert study.p95_finding(g(("pi", 1.0, 0.75, 1.25)), lab) == "step, physics: only PI ran."


def test_draws_are_numpys_with_the_defaults_and_bounds_of_the_spec():
    """Each distribution is numpy's own draw from the same generator: normal with mean 0
    unless given, lognormal as mean·exp(N(0, σ)), uniform on [low, high); a bound clips the
    normal and the lognormal only."""
    def pair():
        return np.random.default_rng(5), np.random.default_rng(5)

    a, b = pair()
    assert np.array_equal(study.draw({"dist": "normal", "std": 0.5}, a, 100), b.normal(0.0, 0.5, 100))
    a, b = pair()
    assert np.array_equal(study.draw({"dist": "normal", "mean": 2.0, "std": 0.5, "high": 2.1}, a, 100),
                          np.minimum(b.normal(2.0, 0.5, 100), 2.1))
    a, b = pair()
    assert np.array_equal(study.draw({"dist": "lognormal", "mean": 0.1, "sigma": 0.3, "low": 0.09}, a, 100),
                          np.maximum(0.1 * np.exp(b.normal(0.0, 0.3, 100)), 0.09))
    a, b = pair()
    assert np.array_equal(study.draw({"dist": "uniform", "low": 1.0, "high": 2.0}, a, 100), b.uniform(1.0, 2.0, 100))
    a, b = pair()
    assert float(study.draw({"dist": "normal", "std": 1.0}, a)) == float(b.normal(0.0, 1.0))


def test_sample_values_draw_in_sorted_field_order_from_the_samples_own_generator():
    """default_rng([seed, sample]) draws the fields in sorted order: push.force and then its
    direction in [0, 2π), every anchor coordinate (4 × 2; a mean given is honoured), the mass;
    a grid point takes `samples` consecutive samples, and without uncertainty one each."""
    spec = study.parse_spec({"scenarios": ["step"], "controllers": ["pi"], "plants": ["kinematic"], "samples": 2, "seed": 4,
                             "grid": {"controller.pi.kp": [5.0, 10.0]},
                             "uncertain": {"robot.mass": {"dist": "lognormal", "mean": 0.1, "sigma": 0.3},
                                           "robot.anchor_error": {"dist": "normal", "mean": 0.002, "std": 0.001},
                                           "push.force": {"dist": "uniform", "low": 1.0, "high": 3.0}}})
    assert spec.n_samples == 4
    for sample in range(4):
        rng = np.random.default_rng([4, sample])
        want = {"controller.pi.kp": (5.0, 10.0)[sample // 2], "push.force": float(rng.uniform(1.0, 3.0)),
                "push.angle": float(rng.uniform(0.0, 2 * np.pi)),
                "robot.anchor_error": [float(v) for v in rng.normal(0.002, 0.001, 8)],
                "robot.mass": float(0.1 * np.exp(rng.normal(0.0, 0.3)))}
        assert study.sample_values(spec, sample) == want
    assert np.mean(study.sample_values(spec, 0)["robot.anchor_error"]) > 0.0005  # the mean is not dropped
    grid = study.parse_spec({"scenarios": ["step"], "controllers": ["pi"], "plants": ["kinematic"], "samples": 3,
                             "grid": {"controller.pi.kp": [5.0, 10.0, 20.0]}})
    assert grid.n_samples == 3 and [study.sample_values(grid, i) for i in range(3)] == [
        {"controller.pi.kp": 5.0}, {"controller.pi.kp": 10.0}, {"controller.pi.kp": 20.0}]


def test_a_distribution_parameter_it_does_not_take_is_refused_in_one_line():
    spec = {"scenarios": ["step"], "controllers": ["pi"], "plants": ["kinematic"],
            "uncertain": {"robot.mass": {"dist": "uniform", "low": 0.05, "high": 0.2, "mean": 0.1}}}
    with pytest.raises(study.ConfigError, match="'robot.mass': a uniform distribution takes low, high, not 'mean'"):
        study.parse_spec(spec)
    spec["uncertain"] = {"robot.mass": {"dist": "normal", "std": 0.01, "mena": 0.1}}
    with pytest.raises(study.ConfigError, match="a normal distribution takes mean, std, low, high, not 'mena'"):
        study.parse_spec(spec)


def write_study(study_dir, spec, table):
    """A study directory as `study.execute` leaves it: spec.json and one part of rows."""
    (study_dir / "rows").mkdir()
    (study_dir / "spec.json").write_text(json.dumps({"spec": study.parse_spec(spec).to_dict()}))
    study.write_part(table, study_dir / "rows" / "part-00000.parquet")


def write_hand_study(study_dir):
    """One scenario, two controllers, two plants, four samples; a failed and a refused row."""
    spec = {"name": "hand", "scenarios": ["step"], "controllers": ["pi", "smc"], "plants": ["kinematic", "physics"],
            "duration": 2.0, "samples": 4, "seed": 3,
            "uncertain": {"robot.mass": {"dist": "uniform", "low": 0.1, "high": 0.4},
                          "scenario.delay": {"dist": "uniform", "low": 0.0, "high": 1.999}}}
    ise = {("kinematic", "pi"): [1.0, 2.0, 3.0, 4.0], ("kinematic", "smc"): [2.0, 3.0, 4.0, None],
           ("physics", "pi"): [1.0, 2.0, 4.0, 8.0], ("physics", "smc"): [3.0, 3.0, 3.0, None]}
    table = []
    for (pl, c), vals in ise.items():
        for i, v in enumerate(vals):
            status = "ok" if v is not None else ("refused" if pl == "kinematic" else "failed")
            table.append({"sample": i, "scenario": "step", "plant": pl, "controller": c, "status": status,
                          "message": "" if v is not None else "why", "ise": np.nan if v is None else v,
                          "max_deviation": 0.001 * (v or 0), "tension_min": np.nan if pl == "kinematic" else 0.5,
                          "applied.mass": 0.1 * (i + 1), "applied.delay": i // 2, "applied.seed": 7 + i})
    write_study(study_dir, spec, table)


def test_the_study_report_from_a_hand_made_table(tmp_path):
    """report() on a study directory written here (one scenario, two controllers, two plants,
    four samples; a failed and a refused row): its counts, each table's cells from their own
    columns, the spread sentence (p95 − p5)/p50, the strongest driver per group with its
    significance, the linear analysis at the delays applied, and the CSVs beside it."""
    write_hand_study(tmp_path)
    text = study.report(tmp_path)
    lines = text.splitlines()
    assert lines[0] == "# Study hand: 4 samples × 1 scenarios × 2 controllers × 2 plants"
    assert lines[2] == ("Rows: 16 (14 ok, 1 failed, 1 refused before simulating). Seed 3. Uncertain: robot.mass, "
                        "scenario.delay; grid: none.")
    s = study.summary(study.read_table(tmp_path))
    x = s.iloc[2]  # physics, pi: 1, 2, 4, 8
    assert (f"| step | physics | PI | 4 | 3.75 | 1.15 | 3 [{x.ise_p50_lo:.3g}, {x.ise_p50_hi:.3g}] | 7.4 "
            f"[{x.ise_p95_lo:.3g}, {x.ise_p95_hi:.3g}] | 0.00375 | 0.00115 | 0.003 | 0.0074 | 0.5 | 0.5 | 0.5 | 0.5 |") in lines
    assert "| step | kinematic | SMC | 3 | 3 | 2.1 | 3 [" in text and "| nan | nan | nan | nan |" in text
    r = study.rank_first(study.read_table(tmp_path))
    assert [ln for ln in lines if ln.startswith("| step | kinematic | PI | 1.000 |")] == [
        f"| step | kinematic | PI | 1.000 | [{r.p_first_lo[0]:.3f}, {r.p_first_hi[0]:.3f}] | 3 |"]
    assert "| step | physics | PI | 0.667 |" in text and "| step | physics | SMC | 0.333 |" in text
    kin = [ln for ln in lines if ln.startswith("- step, kinematic: ")]
    assert len(kin) == 1 and kin[0].endswith(" Relative spread (p95 − p5)/p50: narrowest SMC (0.600); each: PI 1.080, "
                                             "SMC 0.600.")
    assert any(ln.endswith("narrowest SMC (0.000); each: PI 2.083, SMC 0.000.") for ln in lines)
    dr = study.drivers(study.read_table(tmp_path), ["applied.mass", "applied.delay"])
    mass = dr[(dr.plant == "physics") & (dr.controller == "pi") & (dr.parameter == "applied.mass")].iloc[0]
    assert mass.spearman_ise == pytest.approx(1.0) and mass.p_value >= 0.05
    assert (f"| step | physics | PI | applied.mass (not significant) | +1.000 | {mass.p_value:.3g} |") in lines
    delay = dr[(dr.plant == "kinematic") & (dr.controller == "pi")]
    assert delay.parameter.tolist() == ["applied.delay"]  # the kinematic plant does not use the mass
    assert f"| step | kinematic | PI | applied.delay (not significant) | {delay.spearman_ise.iloc[0]:+.3f} |" in text
    assert "applied.seed" not in text
    assert "## Linear analysis at the delays the study applied (sampled kinematic plant, nominal gains)" in lines
    assert "| PI | 0 |" in text and "| PI | 1 |" in text and "| SMC | 1 |" in text
    for name in ("summary.csv", "rank_first.csv", "drivers.csv", "study_ise.png"):
        assert (tmp_path / name).stat().st_size > 0
    assert pd.read_csv(tmp_path / "summary.csv")["ise_p95"].tolist() == pytest.approx(s["ise_p95"].tolist())


def test_the_study_reports_header_and_a_study_in_which_nothing_ran(tmp_path):
    """The header lines word for word (a grid of two fields listed with commas, no
    uncertainty: 'none'); a table without one completed run: the counts and the three most
    frequent reasons, nothing else."""
    spec = {"name": "g", "scenarios": ["step"], "controllers": ["pi"], "plants": ["kinematic"], "duration": 2.0,
            "grid": {"controller.pi.kp": [5.0, 10.0], "controller.pi.ki": [0.0, 0.1]}}
    reasons = ["diverged"] * 3 + ["left the frame"] * 2 + ["nan"] * 1 + ["refused: slack"] * 1
    table = [{"sample": i, "scenario": "step", "plant": "kinematic", "controller": "pi",
              "status": "refused" if r.startswith("refused") else "failed", "message": r, "ise": np.nan}
             for i, r in enumerate(reasons)]
    write_study(tmp_path, spec, table)
    assert study.report(tmp_path) == (
        "# Study g: 4 samples × 1 scenarios × 1 controllers × 1 plants\n\n"
        "Rows: 7 (0 ok, 6 failed, 1 refused before simulating). Seed 0. Uncertain: none; grid: controller.pi.kp, "
        "controller.pi.ki.\n\n"
        "No run completed, so there is no statistic to report. The most frequent reasons:\n\n"
        "- 3 rows: diverged\n- 2 rows: left the frame\n- 1 rows: nan\n")


def test_the_study_reports_section_heads_and_table_headers(tmp_path):
    write_hand_study(tmp_path)
    lines = study.report(tmp_path).splitlines()
    assert lines[1] == lines[3] == "" and lines[4] == (
        "## ISE (x + y), max deviation after 10 s (m), min tension after 10 s (N): mean / p5 / p50 / p95")
    assert lines[5] == "" and lines[6] == (
        "| scenario | plant | controller | runs | ISE mean | ISE p5 | ISE p50 | ISE p95 | max dev mean | max dev p5 | "
        "max dev p50 | max dev p95 | min T mean | min T p5 | min T p50 | min T p95 |")
    heads = [ln for ln in lines if ln.startswith("## ")]
    assert heads[1:] == ["## Probability of the lowest ISE", "## What the numbers show",
                         "## Which uncertainty drives ISE (Spearman rank correlation of the applied values)",
                         "## Linear analysis at the delays the study applied (sampled kinematic plant, nominal gains)"]
    assert "| scenario | plant | controller | P(first) | 95 % interval | samples |" in lines
    assert "| scenario | plant | controller | strongest parameter | ρ | p (permutation) |" in lines
    assert ("ISE p50 and p95 with their percentile-bootstrap 95% intervals (1000 resamples of the samples); P(first) "
            "likewise.") in lines
    assert ("ρ against ISE x + y, p from 999 permutations; a plant without forces is not correlated with the mass, the "
            "servo or the push, which it does not use.") in lines
    assert "All correlations: drivers.csv. Figures: study_ise.png (ECDF of ISE per controller)." in lines


def test_the_run_reports_tables_at_their_edges():
    """No controller: the ISE table still has its X and Y rows and the plants table its axis
    columns; the tension range after the first second where the metrics give it."""
    from cddr_mj.outputs import tables

    assert tables.ise_table({}).splitlines()[2:] == ["| X | — | — |", "| Y | — | — |"]  # Δ of no pair: —
    assert tables.plants_table({"kinematic": {}, "physics": {}}, "kinematic", "physics", {}).splitlines()[0] == (
        "| controller | ISE x kinematic | ISE y kinematic | ISE x physics | ISE y physics | max dev mm | RMS dev mm | "
        "tension N after 1 s | slack % |")
    k = {"ise": {"x": 0.001, "y": 0.002}}
    p = {"ise": {"x": 0.003, "y": 0.004}, "tension_min": 0.1, "tension_max": 9.0, "tension_min_after_1s": 0.5,
         "tension_max_after_1s": 4.25, "slack_fraction": 0.125}
    row = tables.plants_table({"kinematic": {"pi": k}, "physics": {"pi": p}}, "kinematic", "physics",
                              {"pi": {"max_deviation": 0.0012345, "rms_deviation": 0.0005}}).splitlines()[2]
    assert row == "| PI | 0.001000 | 0.002000 | 0.003000 | 0.004000 | 1.234 | 0.500 | 0.50 … 4.25 | 12.5 |"


def test_the_intervals_use_their_documented_seeds():
    """With enough distinct values the percentile bootstrap depends on its seed: summary's
    intervals are those of seed [group, q] and rank_first's of seed [column, row], not of a
    default seed (nor of an unseeded generator: the same table twice gives the same numbers)."""
    rng = np.random.default_rng(11)
    a, b = rng.lognormal(0.0, 0.5, 40), rng.lognormal(0.1, 0.5, 40)
    df = pd.DataFrame(rows({("step", "physics", "pi"): list(a), ("step", "physics", "smc"): list(b)}))
    s = study.summary(df)
    for k, v in enumerate((a, b)):
        for q in (50, 95):
            want = boot_by_hand(v, lambda x, q=q: np.percentile(x, q), [k, q])
            assert want != pytest.approx(boot_by_hand(v, lambda x, q=q: np.percentile(x, q), 0), rel=1e-9)
            assert (s.iloc[k][f"ise_p{q}_lo"], s.iloc[k][f"ise_p{q}_hi"]) == pytest.approx(want, rel=1e-12)
    r = study.rank_first(df)
    for j, x in enumerate(r.itertuples()):
        wins = (a < b) if x.controller == "pi" else (b < a)
        want = boot_by_hand(wins.astype(float), np.mean, [j, j])
        assert (x.p_first_lo, x.p_first_hi) == pytest.approx(want, rel=1e-12)
    assert study.summary(df).equals(s) and study.rank_first(df).equals(r)
