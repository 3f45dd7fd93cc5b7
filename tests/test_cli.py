"""The command line, called as main([...]) the way a user types it."""

import json
import re
import os
import stat
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from cddr_mj.cli.run import config_from_args, main, parse
import cddr_mj

FAST = ["--duration", "3", "--no-video", "--no-figures", "--quiet"]


def run_dirs(out: Path):
    """Everything under --out, hidden entries included: nothing but complete or .failed
    run directories may be left there."""
    return sorted(out.iterdir())


def test_main_writes_a_complete_directory(tmp_path, capsys):
    assert main(["step", "--duration", "3", "--no-video", "--no-figures", "--out", str(tmp_path)]) == 0
    (d,) = run_dirs(tmp_path)
    assert d.name.startswith("step-") and not d.name.endswith(".failed")
    for f in ("config.json", "metrics.json", "report.md", "trajectories.npz"):
        assert (d / f).stat().st_size > 0
    m = json.loads((d / "metrics.json").read_text())
    assert m["scenario"] == "step"
    assert set(m["runs"]) == {"kinematic", "physics"}
    assert set(m["runs"]["physics"]) == {"pi", "smc", "fuzzy_smc"}
    assert set(m["runs"]["physics"]["pi"]["ise"]) == {"x", "y"}
    cfg = json.loads((d / "config.json").read_text())
    assert cfg["versions"]["mujoco"] == "4.0.1"
    assert cfg["config"]["timing"]["ts"] == 0.1
    with np.load(d / "trajectories.npz") as npz:
        assert npz["physics__smc__tension_dense"].shape[1] == 4
        assert npz["kinematic__pi__t"].shape == (30,)
    out = capsys.readouterr().out
    assert "| X |" in out and "Δ1 %" in out and "kinematic vs physics" in out
    assert (d / "report.md").read_text() in out


def test_config_json_reruns_the_same_run(tmp_path):
    from cddr_mj.model.config import RunConfig
    from cddr_mj.pipeline.experiment import run_all

    assert main(["square", *FAST, "--controllers", "smc", "--kv", "150", "--out", str(tmp_path)]) == 0
    (d,) = run_dirs(tmp_path)
    cfg = RunConfig.from_dict(json.loads((d / "config.json").read_text())["config"])
    assert cfg.physics.kv == 150.0 and cfg.controllers == ("smc",)
    again = run_all(cfg).metrics_json()
    assert json.loads((d / "metrics.json").read_text()) == json.loads(json.dumps(again))


def test_same_config_same_bytes(tmp_path):
    for i in range(2):
        assert main(["square", *FAST, "--out", str(tmp_path / str(i))]) == 0
    a, b = (run_dirs(tmp_path / str(i))[0] for i in range(2))
    assert (a / "metrics.json").read_bytes() == (b / "metrics.json").read_bytes()
    assert (a / "report.md").read_bytes() == (b / "report.md").read_bytes()


def test_waypoints_from_cli_and_file(tmp_path):
    assert main(["waypoints", *FAST, "--points", "0.1,0.1;-0.1,0.1", "--path-speed", "0.2", "--out", str(tmp_path / "a")]) == 0
    f = tmp_path / "pts.json"
    f.write_text(json.dumps([[0.1, 0.1], [-0.1, 0.1]]))
    assert main(["waypoints", *FAST, "--points-file", str(f), "--path-speed", "0.2", "--out", str(tmp_path / "b")]) == 0
    a, b = (run_dirs(tmp_path / s)[0] for s in "ab")
    assert (a / "metrics.json").read_bytes() == (b / "metrics.json").read_bytes()


BAD = [
    (["spiral"], "invalid choice"),
    (["step", "--target", "0.5,0"], "outside the workspace"),
    (["step", "--target", "0.34,0.34"], "within 0.02 m of anchor_3"),
    (["square", "--side", "0.8"], "square corner"),
    (["waypoints"], "needs at least one point"),
    (["waypoints", "--points", "0.1,0.1;0.4,0.1"], "waypoint"),
    (["step", "--ts", "0"], "ts must be > 0"),
    (["step", "--ts", "-0.1"], "ts must be > 0"),
    (["step", "--ts", "0.0015"], "whole multiple of the physics step"),
    (["step", "--kp", "-1"], "kp must be >= 0"),
    (["step", "--ki", "nan"], "--ki must be a finite number"),
    (["step", "--k1", "inf"], "--k1 must be a finite number"),
    (["step", "--controllers", "pi,mpc"], "unknown controller 'mpc'"),
    (["step", "--mass", "0"], "mass must be > 0"),
    (["step", "--size", "640by480"], "WxH"),
    (["step", "--duration", "0.04"], "at least one sample period"),
    (["step", "--speed", "-1"], "video speed must be > 0"),
    (["waypoints", "--points", "0.1,0.1", "--path-speed", "0"], "path speed must be > 0"),
    (["waypoints", "--points-file", "/nonexistent/points.json"], "cannot read --points-file"),
    (["step", "--fps", "0"], "fps must be a positive integer"),
    (["step", "--target", "a,b"], "expected 'X,Y'"),
]


@pytest.mark.parametrize("argv, words", BAD)
def test_bad_input_is_one_line_and_leaves_nothing(tmp_path, capsys, argv, words):
    code = main([*argv, "--no-video", "--quiet", "--out", str(tmp_path)])
    err = capsys.readouterr().err
    assert code == 2
    assert words in err
    assert len(err.strip().splitlines()) == 1, err
    assert "Traceback" not in err
    assert not tmp_path.exists() or run_dirs(tmp_path) == []


def test_unwritable_out(tmp_path, capsys):
    if os.geteuid() == 0:
        target = Path("/proc/cddr-mj-cannot-write-here")  # root can write anywhere else
    else:
        target = tmp_path / "ro"
        target.mkdir()
        target.chmod(stat.S_IRUSR | stat.S_IXUSR)
    code = main(["step", *FAST, "--out", str(target / "runs")])
    err = capsys.readouterr().err
    assert code == 2 and "cannot write runs into" in err and "--out" in err
    assert len(err.strip().splitlines()) == 1


def test_a_failed_run_is_marked_failed(tmp_path, capsys):
    code = main(["step", *FAST, "--kp", "40", "--controllers", "pi", "--out", str(tmp_path)])
    err = capsys.readouterr().err
    assert code == 1 and re.search(r"pi on the (kinematic|physics) plant stopped at t=", err)
    (d,) = run_dirs(tmp_path)
    assert d.name.endswith(".failed")
    assert "runaway" in (d / "error.txt").read_text()
    assert not (d / "metrics.json").exists()


def test_help_exits_zero(capsys):
    assert main(["--help"]) == 0
    out = capsys.readouterr().out
    assert "--controllers" in out and "--fuzzy-backend" in out and "--video-per-controller" in out


def test_module_entry_point(tmp_path):
    r = subprocess.run([sys.executable, "-m", "cddr_mj.run", "step", *FAST, "--out", str(tmp_path)],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    assert len(run_dirs(tmp_path)) == 1


def test_an_internal_error_is_one_line_and_marked_failed(tmp_path, capsys, monkeypatch):
    import cddr_mj.pipeline.experiment as experiment

    def boom(*a, **k):
        raise ZeroDivisionError("simulated bug")

    monkeypatch.setattr(experiment, "write_results", boom)
    code = main(["step", *FAST, "--out", str(tmp_path)])
    err = capsys.readouterr().err
    assert code == 1 and "internal error: ZeroDivisionError: simulated bug" in err
    assert len(err.strip().splitlines()) == 1
    (d,) = run_dirs(tmp_path)
    assert d.name.endswith(".failed") and "Traceback" in (d / "error.txt").read_text()


def test_run_directory_lifecycle(tmp_path, monkeypatch):
    """While a run works only `.<name>.partial/` exists; after success only `<name>/`;
    after a failure only `<name>.failed/`."""
    import cddr_mj.pipeline.experiment as experiment

    seen = []
    real = experiment.run_all

    def spy(cfg, *a, **k):
        seen.append(sorted(p.name for p in tmp_path.iterdir()))
        return real(cfg, *a, **k)

    monkeypatch.setattr(experiment, "run_all", spy)
    assert main(["step", *FAST, "--out", str(tmp_path)]) == 0
    (during,) = seen
    assert len(during) == 1 and during[0].startswith(".step-") and during[0].endswith(".partial")
    (d,) = run_dirs(tmp_path)
    assert d.name == during[0][1:-len(".partial")]
    assert not [p for p in d.rglob(".*")]  # nothing hidden inside either
    assert main(["step", *FAST, "--kp", "40", "--controllers", "pi", "--out", str(tmp_path / "f")]) == 1
    (f,) = run_dirs(tmp_path / "f")
    assert f.name.endswith(".failed") and (f / "error.txt").read_text().strip()


@pytest.mark.parametrize("argv, words", [
    (["step", "--delta", "0.2", "--controllers", "pi"], "--delta sets a parameter of fuzzy_smc, smc, which this run does not use"),
    (["step", "--hold-at", "0.1,0"], "--hold-at sets a parameter of disturbance"),
    (["step", "--reference-file", "x.csv"], "--reference-file sets a parameter of timed"),
    (["square", "--target", "0.1,0.1"], "--target sets a parameter of step"),
    (["step", "--points-file", "p.json"], "--points-file is for the waypoints scenario, not step"),
])
def test_flags_of_parts_the_run_does_not_use_are_refused_by_name(tmp_path, capsys, argv, words):
    assert main([*argv, "--no-video", "--quiet", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and words in err[0]
    assert list(tmp_path.iterdir()) == []


def test_a_flag_shared_with_a_chosen_controller_is_applied():
    """--lam sets SMC's and Fuzzy-SMC's lambda: with only SMC chosen it is used, not refused."""
    cfg = config_from_args(parse(["step", "--lam", "0.7", "--controllers", "pi,smc"]))
    assert cfg.params_of("smc").lam == 0.7


@pytest.mark.parametrize("argv, kw", [
    (["square"], {}),
    (["step", "--kp", "3", "--lam", "0.7", "--controllers", "pi,smc", "--mass", "0.2", "--no-video"],
     dict(kp=3.0, lam=0.7, controllers=("pi", "smc"), mass=0.2, video=False)),
    (["step", "--set", "smc.lam=0.9", "--kp", "4", "--duration", "5", "--robot", "kntu", "--target", "0.1,0.05"],
     dict(params={"smc": {"lam": 0.9}}, kp=4.0, duration=5.0, robot="kntu", target=(0.1, 0.05))),
])
def test_the_cli_builds_its_config_with_the_api_builder(argv, kw):
    """One builder: the config of a command line equals api.config of the same values."""
    assert config_from_args(parse(argv)) == cddr_mj.config(argv[0], **kw)


def test_the_paper_config_is_the_api_config_and_todays():
    """paper.base_config goes through api.config and equals the config it built before."""
    from cddr_mj.model.config import OutputConfig, RunConfig, ScenarioConfig, VideoConfig
    from cddr_mj.studies.paper import base_config

    for kind, dur in (("step", None), ("square", 20.0)):
        sc = ScenarioConfig(kind=kind) if dur is None else ScenarioConfig(kind=kind, duration=dur)
        before = RunConfig(scenario=sc, controllers=("pi", "smc", "fuzzy_smc"), plants=("kinematic", "physics"),
                           output=OutputConfig(video=VideoConfig(enabled=False)))
        assert base_config(kind, dur) == before


def test_a_run_validates_its_config_once(tmp_path, monkeypatch):
    """The CLI, execute and run_all each ask for validation; the workspace check runs once."""
    from cddr_mj.pipeline import experiment
    calls = []
    real = experiment.check_robot_points
    monkeypatch.setattr(experiment, "check_robot_points", lambda *a, **k: calls.append(1) or real(*a, **k))
    assert main(["step", "--duration", "1", "--no-video", "--no-figures", "--quiet", "--out", str(tmp_path)]) == 0
    assert len(calls) == 2  # the start, then the reference's path


def test_a_timed_reference_file_is_read_once_per_run(tmp_path, monkeypatch):
    """Validation, six runs and the records share one reference object: its file is read once."""
    import importlib

    references = importlib.import_module("cddr_mj.control.references")  # (cddr_mj.references is the registry)

    f = tmp_path / "pts.csv"
    f.write_text("t,x,y\n0,0,0\n1,0.1,0\n2,0.1,0.1\n")
    reads = []
    real = references.read_timed_rows
    monkeypatch.setattr(references, "read_timed_rows", lambda p: reads.append(p) or real(p))
    assert main(["timed", "--reference-file", str(f), "--duration", "3", "--no-video", "--no-figures", "--quiet",
                 "--workers", "1", "--out", str(tmp_path / "o")]) == 0
    assert reads == [str(f)]


def test_a_run_checks_its_resources_once(tmp_path, monkeypatch):
    """validate() holds the resource check (memory, steps, the disk of --out): once per run."""
    from cddr_mj.pipeline import experiment
    calls = []
    real = experiment.check
    monkeypatch.setattr(experiment, "check", lambda *a, **k: calls.append(a[1:]) or real(*a, **k))
    assert main(["step", "--duration", "1", "--no-video", "--no-figures", "--quiet", "--out", str(tmp_path)]) == 0
    assert calls == [(tmp_path,)]
