"""Studies: a row depends only on (spec, seed, sample) — the same table on 1 and 2 workers,
after a resume, and after a worker is killed mid-study — and bad specs are one line."""

import json
import threading
import time

import numpy as np
import pandas as pd
import pytest

from cddr_mj.core.errors import ConfigError
from cddr_mj.studies import study
from cddr_mj.cli import study as study_cli
SPEC = {
    "name": "t", "scenarios": ["step"], "controllers": ["pi", "smc"], "plants": ["kinematic", "physics"],
    "duration": 2.0, "samples": 6, "seed": 3,
    "uncertain": {"robot.mass": {"dist": "lognormal", "mean": 0.1, "sigma": 0.3, "low": 0.05, "high": 0.5},
                  "robot.anchor_error": {"dist": "normal", "std": 0.003},
                  "scenario.sensor_noise": {"dist": "uniform", "low": 0.0, "high": 5e-4},
                  "push.force": {"dist": "uniform", "low": 0.0, "high": 3.0}},
}


def run(tmp_path, name, argv):
    f = tmp_path / f"{name}.json"
    f.write_text(json.dumps(SPEC))
    out = tmp_path / name
    assert study_cli.main([str(f), "--quiet", "--out", str(out), "--batch", "2", *argv]) == 0
    (d,) = out.iterdir()
    return d


def test_one_and_two_workers_give_identical_tables(tmp_path):
    a = study.read_table(run(tmp_path, "one", ["--workers", "1"]))
    b = study.read_table(run(tmp_path, "two", ["--workers", "2"]))
    assert len(a) == 6 * 2 * 2 and (a["status"] == "ok").all()
    pd.testing.assert_frame_equal(a, b)
    assert a.groupby("sample")["robot.mass"].nunique().max() == 1  # one draw per sample, shared by its rows
    assert a["robot.mass"].nunique() == 6


def test_rows_equal_a_direct_run_of_the_sampled_config(tmp_path):
    d = run(tmp_path, "direct", ["--workers", "1"])
    t = study.read_table(d)
    spec = study.parse_spec(SPEC)
    import cddr_mj

    cfg = study.sample_config(spec, "step", 4)
    m = cddr_mj.simulate(cfg, "smc", "physics").metrics()
    row = t[(t["sample"] == 4) & (t.controller == "smc") & (t.plant == "physics")].iloc[0]
    assert row["ise_x"] == m["ise"]["x"] and row["ise"] == m["ise"]["x"] + m["ise"]["y"]
    assert cfg.robot.anchor_offsets and cfg.scenario.disturbances  # the controller's anchors are nominal
    assert cfg.robot.anchors == cddr_mj.config().robot.anchors


def test_resume_redoes_only_what_is_missing(tmp_path):
    d = run(tmp_path, "r", ["--workers", "1"])
    full = study.read_table(d)
    parts = sorted((d / "rows").glob("part-*.parquet"))
    keep = {p.name: p.stat().st_mtime_ns for p in parts[1:]}
    parts[0].unlink()
    assert study_cli.main(["--resume", str(d), "--quiet", "--workers", "1"]) == 0
    pd.testing.assert_frame_equal(study.read_table(d), full)
    assert {p.name: p.stat().st_mtime_ns for p in sorted((d / "rows").glob("part-*.parquet"))[1:]} == keep
    assert (d / "report.md").read_text().startswith("# Study t")


def test_resume_redoes_damaged_parts(tmp_path, capsys):
    """A part that is garbage, empty or cut short (footer gone) is not a finished batch:
    --resume redoes it (and says so) and the table equals the undamaged one."""
    d = run(tmp_path, "r", ["--workers", "1"])
    full = study.read_table(d)
    parts = sorted((d / "rows").glob("part-*.parquet"))
    assert len(parts) >= 3
    parts[0].write_bytes(b"PAR1 not a parquet file")
    parts[1].write_bytes(b"")
    parts[2].write_bytes(parts[2].read_bytes()[:-20])
    assert study_cli.main(["--resume", str(d), "--workers", "1"]) == 0
    err = capsys.readouterr().err
    assert all(f"{p.name} was damaged; it is redone" in err for p in parts[:3]) and "Traceback" not in err
    pd.testing.assert_frame_equal(study.read_table(d), full)


def test_a_killed_worker_loses_and_duplicates_no_row(tmp_path):
    psutil = pytest.importorskip("psutil")
    ref = study.read_table(run(tmp_path, "ref", ["--workers", "1"]))
    spec = dict(SPEC, samples=12)
    f = tmp_path / "k.json"
    f.write_text(json.dumps(spec))
    killed = []

    def killer():
        me = psutil.Process()
        for _ in range(600):
            time.sleep(0.05)
            workers = []
            for p in me.children(recursive=True):
                try:  # a child may end between the listing and the reading of its command line
                    line = " ".join(p.cmdline())
                except psutil.Error:
                    continue
                # a Dask worker: spawned by its nanny (multiprocessing's spawn_main) or named
                # dask; never Python's resource tracker, which is a multiprocessing child too
                if "resource_tracker" in line or "semaphore_tracker" in line:
                    continue
                if "dask" in line.lower() or "spawn_main" in line:
                    workers.append(p)
            parts = list((tmp_path / "k").glob("*/rows/part-*.parquet"))
            if parts and workers:
                try:
                    workers[-1].kill()
                except psutil.Error:
                    continue
                killed.append(workers[-1].pid)
                return

    th = threading.Thread(target=killer)
    th.start()
    assert study_cli.main([str(f), "--quiet", "--out", str(tmp_path / "k"), "--batch", "1", "--workers", "2"]) == 0
    th.join()
    assert killed, "no worker was killed"
    (d,) = (tmp_path / "k").iterdir()
    t = study.read_table(d)
    assert len(t) == 12 * 4 and not t.duplicated(["sample", "scenario", "controller", "plant"]).any()
    pd.testing.assert_frame_equal(t[t["sample"] < 6].reset_index(drop=True), ref)


@pytest.mark.parametrize("patch, words", [
    ({"uncertain": {"robot.massa": {"dist": "uniform", "low": 0.1, "high": 0.2}}}, "unknown field 'robot.massa'"),
    ({"uncertain": {"robot.mass": {"dist": "normal", "mean": 0.1, "std": 1.0}}}, "mass must be > 0"),
    ({"uncertain": {"robot.mass": {"dist": "cauchy"}}}, "dist must be one of"),
    ({"samples": 0}, "--samples must be >= 1"),
    ({"colour": 1}, "study spec has no key 'colour'"),
])
def test_bad_specs_are_one_line_and_write_nothing(tmp_path, capsys, patch, words):
    f = tmp_path / "bad.json"
    f.write_text(json.dumps({**SPEC, **patch}))
    assert study_cli.main([str(f), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert words in err and len(err.strip().splitlines()) == 1 and "Traceback" not in err
    assert not (tmp_path / "o").exists() or list((tmp_path / "o").iterdir()) == []


def test_unreachable_scheduler_is_one_line_within_the_timeout(tmp_path, capsys):
    t = time.perf_counter()
    assert study_cli.main(["robustness", "--samples", "1", "--scheduler", "tcp://127.0.0.1:9", "--timeout", "2",
                       "--out", str(tmp_path / "o")]) == 2
    assert time.perf_counter() - t < 30
    err = capsys.readouterr().err
    assert "cannot reach the Dask scheduler" in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "o").exists() or list((tmp_path / "o").iterdir()) == []


def test_draws_follow_their_distributions():
    rng = np.random.default_rng(0)
    x = study.draw({"dist": "lognormal", "mean": 0.1, "sigma": 0.2}, rng, 20000)
    assert np.median(x) == pytest.approx(0.1, rel=0.02)
    x = study.draw({"dist": "normal", "mean": 1.0, "std": 2.0, "low": 0.0}, rng, 20000)
    assert x.min() == 0.0 and np.mean(x == 0.0) == pytest.approx(0.3085, abs=0.02)
    x = study.draw({"dist": "uniform", "low": 2.0, "high": 3.0}, rng, 20000)
    assert 2.0 <= x.min() and x.max() <= 3.0 and np.mean(x) == pytest.approx(2.5, abs=0.01)


def test_study_help():
    assert study_cli.main(["--help"]) == 0


def test_rerun_reproduces_rows_bitwise_and_rows_hold_what_was_applied(tmp_path, capsys):
    """Every row has a stable id and the values its run applied (each anchor offset, the
    integer delay, the noise seed, the push); `study rerun DIR ROW` writes an ordinary run
    directory whose ISE equals the row's, bitwise — batched physics rows included."""
    spec = {**SPEC, "samples": 3, "uncertain": {**SPEC["uncertain"],
                                                 "scenario.delay": {"dist": "uniform", "low": 0.0, "high": 2.0}}}
    f = tmp_path / "s.json"
    f.write_text(json.dumps(spec))
    assert study_cli.main([str(f), "--quiet", "--out", str(tmp_path / "o"), "--batch", "3", "--workers", "1"]) == 0
    (d,) = (tmp_path / "o").iterdir()
    t = study.read_table(d).set_index("row")
    parsed = study.parse_spec(spec)
    assert sorted(t.index) == list(range(3 * 2 * 2))
    for row, r in t.iterrows():
        assert study.row_of(parsed, row) == (r["sample"], r["scenario"], r["controller"], r["plant"])
        assert r["applied.delay"] == int(r["scenario.delay"]) and r["applied.delay"] in (0, 1)
        cfg = study.sample_config(parsed, r["scenario"], r["sample"])
        assert [r[f"applied.anchor_{i + 1}_d{c}"] for i in range(4) for c in "xy"] == [
            v for o in cfg.robot.anchor_offsets for v in o]
        assert r["applied.seed"] == cfg.scenario.seed and r["applied.push.fx"] == cfg.scenario.disturbances[0][2]
    for row in (1, 3, 10):  # kinematic, physics (batched with its sample's siblings), physics
        assert study_cli.main(["rerun", str(d), str(row), "--no-video", "--out", str(tmp_path / "re")]) == 0
        (run_dir,) = [p for p in (tmp_path / "re").iterdir() if p.name.endswith(f"row{row}")]
        m = json.loads((run_dir / "metrics.json").read_text())["runs"]
        (plant, runs), = m.items()
        (c, got), = runs.items()
        assert (plant, c) == (t.loc[row, "plant"], t.loc[row, "controller"])
        assert got["ise"]["x"] == t.loc[row, "ise_x"] and got["ise"]["y"] == t.loc[row, "ise_y"]
        assert json.loads((run_dir / "config.json").read_text())["config"]["robot"]["anchor_offsets"]
    capsys.readouterr()
    assert study_cli.main(["rerun", str(d), "99", "--out", str(tmp_path / "re")]) == 2
    assert "row 99 is not in this study (rows 0..11)" in capsys.readouterr().err


def test_drivers_by_hand_and_only_those_a_plant_uses():
    """Spearman's ρ of an exact monotone pair is 1 with a permutation p near 2/4! (the
    exact value for four points); the kinematic plant is not given the mass as a driver."""
    rho, p = study.spearman_permutation(np.array([1.0, 2.0, 3.0, 4.0]), np.array([0.1, 0.4, 0.5, 0.9]))
    assert rho == pytest.approx(1.0) and 0.06 < p < 0.11
    rho, p = study.spearman_permutation(np.array([4.0, 3.0, 2.0, 1.0, 0.0]), np.array([1.0, 2.0, 3.0, 4.0, 5.0]))
    assert rho == pytest.approx(-1.0) and 0.005 < p < 0.04  # exact: 2/120
    rows = []
    for plant in ("kinematic", "physics"):
        for i, (mass, delay) in enumerate(((0.1, 0), (0.2, 1), (0.3, 0), (0.4, 1), (0.5, 1), (0.6, 0))):
            rows.append({"scenario": "step", "plant": plant, "controller": "pi", "status": "ok",
                         "applied.mass": mass, "applied.delay": delay, "ise": mass + (1 if plant == "kinematic" else 0)})
    dr = study.drivers(pd.DataFrame(rows), ["applied.mass", "applied.delay"])
    assert set(dr[dr.plant == "kinematic"].parameter) == {"applied.delay"}
    phys = dr[(dr.plant == "physics") & (dr.parameter == "applied.mass")].iloc[0]
    assert phys.spearman_ise == pytest.approx(1.0) and phys.p_value < 0.01 and phys.samples == 6


def test_summary_p_first_and_the_p95_finding_by_hand():
    """Hand-made rows: the summary's percentiles and their bootstrap intervals contain the
    estimate; P(first) counts the samples each controller wins; the finding names the best
    only where its interval lies below the others', else says the sample is too small."""
    rows = []
    for i in range(40):
        rows += [{"sample": i, "scenario": "step", "plant": "kinematic", "controller": c, "status": "ok", "ise": v,
                  "max_deviation": 0.0, "tension_min": np.nan}
                 for c, v in (("pi", 1.0 + 0.01 * i), ("smc", 2.0 + 0.01 * i), ("fuzzy_smc", 1.0 + 0.011 * i))]
    df = pd.DataFrame(rows)
    s = study.summary(df).set_index("controller")
    assert s.loc["pi", "ise_p50"] == pytest.approx(1.195) and s.loc["smc", "ise_p95"] == pytest.approx(2.0 + 0.3705)
    for c in ("pi", "smc", "fuzzy_smc"):
        assert s.loc[c, "ise_p95_lo"] <= s.loc[c, "ise_p95"] <= s.loc[c, "ise_p95_hi"]
    r = study.rank_first(df).set_index("controller")
    assert r.loc["pi", "p_first"] == pytest.approx(39 / 40) and r.loc["smc", "p_first"] == 0.0  # sample 0: a tie, pi first
    assert r.loc["pi", "p_first_lo"] <= r.loc["pi", "p_first"] <= r.loc["pi", "p_first_hi"]
    lab = str
    g = study.summary(df[df.controller != "fuzzy_smc"])
    assert "lowest p95 ISE pi" in study.p95_finding(g, lab) and "below every other" in study.p95_finding(g, lab)
    close = study.p95_finding(study.summary(df[df.controller != "smc"]), lab)
    assert "the sample is too small to name the lowest p95 ISE" in close and "samples would settle it" in close


def test_draws_with_both_bounds_clip_at_each():
    """normal(0, 1) clipped to [−1, 2]: P(x = −1) = Φ(−1) = 0.1587, P(x = 2) = 1 − Φ(2) = 0.0228;
    lognormal(1, σ 1) clipped to [0.5, 3]: P(x = 0.5) = Φ(ln 0.5) = 0.2441, P(x = 3) = 1 − Φ(ln 3) = 0.1357."""
    rng = np.random.default_rng(1)
    x = study.draw({"dist": "normal", "mean": 0.0, "std": 1.0, "low": -1.0, "high": 2.0}, rng, 40000)
    assert x.min() == -1.0 and x.max() == 2.0
    assert np.mean(x == -1.0) == pytest.approx(0.1587, abs=0.006) and np.mean(x == 2.0) == pytest.approx(0.0228, abs=0.003)
    x = study.draw({"dist": "lognormal", "mean": 1.0, "sigma": 1.0, "low": 0.5, "high": 3.0}, rng, 40000)
    assert x.min() == 0.5 and x.max() == 3.0
    assert np.mean(x == 0.5) == pytest.approx(0.2441, abs=0.006) and np.mean(x == 3.0) == pytest.approx(0.1357, abs=0.006)


@pytest.mark.parametrize("content, argv, words", [
    (b"\x00\x01\xff\xfe", [], "is not UTF-8 text"),
    (b"[1, 2, 3]", [], "must be a table of keys (scenarios, controllers, ...), not a list"),
    (b'{"uncertain": 3}', [], "uncertain must be a table of fields, got int"),
    (b'{"grid": {"robot.mass": 0.1}}', [], "grid field 'robot.mass' must be a list of values"),
    (b'{"uncertain": {"robot.mass": {"dist": "uniform", "low": 0.2, "high": 0.1}}}', [], "low (0.2) must not exceed high (0.1)"),
    (b'{"uncertain": {"robot.mass": {"dist": "normal", "mean": 0.1, "std": -1}}}', [], "std must be >= 0"),
    (b'{"uncertain": {"robot.mass": {"dist": "normal", "mean": 0.1, "std": 0.01, "low": 0.3, "high": 0.2}}}', [],
     "low (0.3) must not exceed high (0.2)"),
    (b'{"grid": {"robot.mass": [0.1, 0.2]}, "uncertain": {"robot.mass": {"dist": "normal", "mean": 0.1, "std": 0.01}}}',
     [], "is both on the grid and uncertain"),
    (b'{"scenarios": "step"}', [], "scenarios must be a list of names"),
    (b'{}', ["--seed", "-1"], "--seed must be a whole number >= 0, got -1"),
    (b'{"uncertain": {"robot.mass": {"dist": "uniform", "low": 0.05, "high": 0.2}}}', ["--samples", "1000000"],
     "more than the 100000 this tool runs"),
])
def test_hostile_specs_are_one_line_and_write_nothing(tmp_path, capsys, content, argv, words):
    f = tmp_path / "spec.json"
    f.write_bytes(content)
    out = tmp_path / "o"
    assert study_cli.main([str(f), "--out", str(out), *argv]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and words in err[0], err
    assert not out.exists() or list(out.iterdir()) == []


def test_a_study_in_which_no_run_completes_reports_why(tmp_path, capsys):
    """Every run unstable (Kp·Ts = 30): the study still ends complete, its report saying no
    run completed and giving the rows' own reason, and index.html is written."""
    f = tmp_path / "allfail.json"
    f.write_text(json.dumps({"name": "allfail", "scenarios": ["step"], "controllers": ["pi"], "plants": ["kinematic"],
                             "duration": 3, "base": {"controller.pi.kp": 300.0}}))
    assert study_cli.main([str(f), "--workers", "1", "--quiet", "--out", str(tmp_path / "o")]) == 0
    (d,) = (tmp_path / "o").iterdir()
    text = (d / "report.md").read_text()
    assert "0 ok, 1 failed" in text and "No run completed" in text and "left the anchor frame" in text
    assert (d / "index.html").exists() and "Traceback" not in capsys.readouterr().err


def test_robot_physics_fields_of_a_spec_set_the_physics_plants_params():
    """Specs name the physics plant's parameters robot.kv, robot.pretension, ... (version
    0.3.0's layout): they set its Params; a study without that plant refuses them."""
    spec = study.parse_spec({**SPEC, "uncertain": {"robot.kv": {"dist": "uniform", "low": 50.0, "high": 200.0}}})
    kv = [study.sample_config(spec, "step", s).plant_params["physics"].kv for s in range(3)]
    assert len(set(kv)) == 3 and all(50.0 <= v <= 200.0 for v in kv)
    assert study.sample_config(spec, "step", 1).physics.kv == kv[1]
    bad = {**SPEC, "plants": ["kinematic"], "uncertain": {"robot.kv": {"dist": "uniform", "low": 50.0, "high": 200.0}}}
    with pytest.raises(ConfigError, match="robot.kv is a parameter of the physics plant"):
        study.sample_config(study.parse_spec(bad), "step", 0)


def test_a_part_parameter_drives_only_that_parts_runs():
    """plant.<name>.* and controller.<name>.* columns (a grid's) are drivers of their own
    part's runs only; other columns of every run that uses them."""
    assert study.uses("physics", "pi", "plant.physics.kv", True) and not study.uses("kinematic", "pi", "plant.physics.kv", False)
    assert study.uses("kinematic", "smc", "controller.smc.lam", False)
    assert not study.uses("kinematic", "pi", "controller.smc.lam", False)
    assert not study.uses("kinematic", "pi", "robot.kv", False) and study.uses("physics", "pi", "robot.kv", True)
    assert study.uses("kinematic", "pi", "applied.delay", False) and study.uses("kinematic", "pi", "plant", False)
    rows = [{"scenario": "step", "plant": pl, "controller": c, "status": "ok", "plant.physics.kv": kv,
             "controller.pi.kp": kp, "ise": kv * kp + (pl == "physics")}
            for pl in ("kinematic", "physics") for c in ("pi", "smc")
            for kv, kp in ((50.0, 1.0), (100.0, 3.0), (150.0, 2.0), (200.0, 4.0))]
    dr = study.drivers(pd.DataFrame(rows), ["plant.physics.kv", "controller.pi.kp"])
    got = {(r.plant, r.controller, r.parameter) for r in dr.itertuples()}
    assert got == {("physics", "pi", "plant.physics.kv"), ("physics", "pi", "controller.pi.kp"),
                   ("physics", "smc", "plant.physics.kv"), ("kinematic", "pi", "controller.pi.kp")}


def test_driver_parameters_by_hand():
    """Drivers come from the applied values (not the seed, not each anchor offset or push
    part: their RMS and the push force stand for them) and the grid's part fields; a table
    without applied values falls back to its robot and scenario draws."""
    cols = ["sample", "applied.mass", "applied.delay", "applied.seed", "applied.anchor_1_dx", "applied.push_time",
            "anchor_error_rms", "push.force", "controller.pi.kp", "plant.physics.kv", "robot.mass", "scenario.delay",
            "ise", "status"]
    assert study.driver_parameters(pd.DataFrame(columns=cols)) == [
        "applied.mass", "applied.delay", "anchor_error_rms", "push.force", "controller.pi.kp", "plant.physics.kv"]
    old = ["sample", "robot.mass", "scenario.delay", "controller.pi.kp", "ise"]
    assert study.driver_parameters(pd.DataFrame(columns=old)) == ["controller.pi.kp", "robot.mass", "scenario.delay"]


def test_applied_values_by_hand():
    """Every value a row's run applied, under its documented name: mass, kv, the integer
    delay, the seed, the noise std, each anchor offset per coordinate (z too on a spatial
    robot) and each push (the first `applied.push`, then `applied.push_2`, ...)."""
    import cddr_mj
    from cddr_mj.studies.draws import applied_values

    cfg = cddr_mj.config("step", mass=0.12, kv=80.0, delay=1, seed=7, sensor_noise=1e-4,
                         anchor_offsets=[[0.001, -0.002], [0, 0], [0, 0], [0, 0.003]],
                         disturbances=[(1.0, 0.5, 2.0, -1.0), (3.0, 0.25, 0.0, 4.0)])
    want = {"applied.mass": 0.12, "applied.kv": 80.0, "applied.delay": 1, "applied.seed": 7,
            "applied.sensor_noise": 1e-4,
            **{f"applied.anchor_{i}_d{c}": v for i, off in enumerate([(0.001, -0.002), (0, 0), (0, 0), (0, 0.003)], 1)
               for c, v in zip("xy", off)},
            "applied.push.t0": 1.0, "applied.push.duration": 0.5, "applied.push.fx": 2.0, "applied.push.fy": -1.0,
            "applied.push_2.t0": 3.0, "applied.push_2.duration": 0.25, "applied.push_2.fx": 0.0,
            "applied.push_2.fy": 4.0}
    got = applied_values(cfg)
    assert got == want and list(got) == list(want)
    assert type(got["applied.delay"]) is int and type(got["applied.seed"]) is int
    assert type(got["applied.anchor_2_dx"]) is float and type(got["applied.sensor_noise"]) is float
    spatial = applied_values(cddr_mj.config("step", robot="ipanema1", anchor_offsets=[[0.001, 0.0, -0.002]] + [[0, 0, 0]] * 7))
    assert (spatial["applied.anchor_1_dx"], spatial["applied.anchor_1_dy"], spatial["applied.anchor_1_dz"]) == (0.001, 0.0, -0.002)
    plain = applied_values(cddr_mj.config("step"))
    assert set(plain) == {"applied.mass", "applied.kv", "applied.delay", "applied.seed", "applied.sensor_noise"}
