"""Trust on a fresh machine and with any input: the documented surface (every cddr_mj name
and command README shows), robot files checked before they reach MuJoCo, self-contained run
and study directories, and every entry point as strict as `run` (one line, the right exit
code, nothing half-written)."""

import importlib
import json
import re
import shutil
from pathlib import Path

import numpy as np
import pytest

import cddr_mj
from cddr_mj.core.errors import ConfigError

ROOT = Path(__file__).resolve().parents[1]
# the documentation: README and the pages of docs/ (what each shows is tested alike)
README = "\n".join([(ROOT / "README.md").read_text(encoding="utf-8")]
                    + [p.read_text(encoding="utf-8") for p in sorted((ROOT / "docs").glob("*.md"))])


def _only_runs(out: Path) -> list[Path]:
    return sorted(p for p in out.iterdir()) if out.exists() else []


# --- the documented surface ------------------------------------------------------------------
def _readme_names() -> list[str]:
    # the table of moved modules names the old ones on purpose (the left column)
    text = re.sub(r"^\| `cddr_mj\.[^|]*\|", "|", README, flags=re.M)
    names = set(re.findall(r"`[^`]*?\b(cddr_mj(?:\.[A-Za-z_]\w*)+)", text))
    # the mutation-testing examples name mutmut's mutants, not the package's API
    return sorted(n for n in names if "mutmut" not in n and not n.endswith("__"))


def _resolve(dotted: str):
    parts = dotted.split(".")
    for i in range(len(parts), 0, -1):
        try:
            obj = importlib.import_module(".".join(parts[:i]))
        except ModuleNotFoundError:
            continue
        for a in parts[i:]:
            obj = getattr(obj, a)
        return obj
    raise ModuleNotFoundError(dotted)


def test_readme_names_enough_of_the_package_to_test():
    found = _readme_names()
    assert {"cddr_mj.tension", "cddr_mj.robot", "cddr_mj.linear", "cddr_mj.config", "cddr_mj.envs",
            "cddr_mj.model.config", "cddr_mj.core.flags", "cddr_mj.sim.simulation"} <= set(found), found


@pytest.mark.parametrize("dotted", _readme_names())
def test_every_cddr_mj_name_readme_mentions_imports(dotted):
    assert _resolve(dotted) is not None


def test_the_thin_aliases_are_the_modules_they_name():
    import cddr_mj.linear
    import cddr_mj.robot
    import cddr_mj.tension
    from cddr_mj.analysis import linear
    from cddr_mj.model import robot, tension

    assert cddr_mj.tension is tension and cddr_mj.robot is robot and cddr_mj.linear is linear
    W = cddr_mj.tension.structure_matrix(((-1, -1), (1, -1), (1, 1), (-1, 1)), (0.0, 0.0))
    d = cddr_mj.tension.distribute(W, np.zeros(2), 1.0, 3.0)
    np.testing.assert_allclose(d.t, 2.0, rtol=0, atol=1e-12)  # the centre: every cable at the band's middle


def _readme_commands() -> list[list[str]]:
    """Every `python -m cddr_mj.X [SUB]` README shows, with the run command's subcommands."""
    cmds = set()
    for mod, sub in re.findall(r"python -m (cddr_mj\.\w+)(?: ([a-z]+)\b)?", README):
        cmds.add((mod,))
        if sub and sub not in ("robustness", "convergence"):  # a built-in study and a bench part are not commands
            cmds.add((mod, sub))
    braces = re.search(r"python -m cddr_mj\.run \{([a-z,]+)\}", README)
    for sub in braces.group(1).split(","):
        cmds.add(("cddr_mj.run", sub))
    return sorted(map(list, cmds))


def test_readme_shows_the_commands():
    cmds = {" ".join(c) for c in _readme_commands()}
    assert {"cddr_mj.run", "cddr_mj.run square", "cddr_mj.run tune", "cddr_mj.study rerun", "cddr_mj.view",
            "cddr_mj.workspace", "cddr_mj.report", "cddr_mj.bench"} <= cmds, cmds


@pytest.mark.parametrize("cmd", _readme_commands(), ids=" ".join)
def test_help_of_every_command_readme_shows(cmd, capsys):
    main = importlib.import_module(cmd[0]).main
    rc = main([*cmd[1:], "--help"])
    out = capsys.readouterr()
    assert rc == 0, out.err
    assert "usage:" in out.out.lower(), out.out[:300]


# --- robot files checked before MuJoCo --------------------------------------------------------
_SPATIAL = 'motion = "spatial_point"\nmass = 1\ngravity = [0, 0, -9.81]\nt_min = 1\nt_max = 100\n'
_TOP = "".join(f"[[cables]]\nanchor = [{x}, {y}, 2.0]\n" for x, y in ((-1, -1), (1, -1), (1, 1), (-1, 1)))
_RIGID = ('motion = "spatial_rigid"\nmass = 1\nt_min = 1\nt_max = 100\n'
          + "".join(f"[[cables]]\nanchor = [{x}, {y}, {z}]\nattachment = [{x / 10}, {y / 10}, 0.0]\n"
                    for x, y, z in ((-1, -1, 0), (1, -1, 0), (1, 1, 0), (-1, 1, 0), (-1, -1, 2), (1, -1, 2),
                                    (1, 1, 2), (-1, 1, 2))))
_PLANAR = 'motion = "planar_point"\nmass = 0.1\n'


def _planar(anchors, extra=""):
    return _PLANAR + extra + "".join(f"[[cables]]\nanchor = [{x}, {y}]\n" for x, y in anchors)


BAD_FILES = [
    # a spatial robot's anchor with two coordinates is not padded with z = 0
    ("anchor2", _SPATIAL + _TOP.replace("[-1, -1, 2.0]", "[-1, -1]"), "cable 1 anchor must be a list of 3 numbers"),
    ("attachment2", _RIGID.replace("t_max = 100\n", "t_max = 100\ninertia = [1, 1, 1]\n").replace(
        "attachment = [-0.1, -0.1, 0.0]", "attachment = [-0.1, -0.1]", 1),
     "cable 1 attachment must be a list of 3 numbers"),
    ("inertia-triangle", _RIGID.replace("t_max = 100\n", "t_max = 100\ninertia = [1, 1, 100]\n"),
     "triangle inequality"),
    ("inertia-length", _RIGID.replace("t_max = 100\n", "t_max = 100\ninertia = [1, 1]\n"), "inertia must be a list of 3"),
    ("inertia-negative", _RIGID.replace("t_max = 100\n", "t_max = 100\ninertia = [1, -1, 1]\n"), "inertia must be > 0"),
    ("collinear", _planar(((0, 0), (1, 0), (2, 0), (3, 0)), "home = [1.5, 0.0]\nbounds = [[0, -1], [3, 1]]\n"),
     "has rank 1 < 2"),
    ("coincident", _planar(((-1, -1), (1, -1), (1, -1), (-1, 1))), "cables 2 and 3 have the same anchor"),
    ("coplanar", 'motion = "spatial_point"\nmass = 1\nhome = [0, 0, 2]\nbounds = [[-2, -2, 1], [2, 2, 3]]\n'
     + _TOP, "has rank 2 < 3"),
    ("zero-length", _planar(((-1, -1), (1, -1), (1, 1), (-1, 1)), "home = [1.0, 1.0]\nbounds = [[-1, -1], [1.5, 1.5]]\n"),
     "cable 3 has zero length"),
    ("home-outside", _planar(((-1, -1), (1, -1), (1, 1), (-1, 1)), "home = [2.0, 0.0]\n"), "home: the home pose"),
    ("home-length", _planar(((-1, -1), (1, -1), (1, 1), (-1, 1)), "home = [0.0]\n"), "home must be a list of 2"),
    ("units", 'motion = "planar_point"\nmass = 5000\ngravity = [0, -9.81, 0]\nt_min = 1\nt_max = 10\n'
     + "".join(f"[[cables]]\nanchor = [{x}, {y}]\n" for x, y in ((-1, -1), (1, -1), (1, 1), (-1, 1))),
     "its weight 4.905e+04 N exceeds what all 4 cables pull at t_max"),
    ("band", _planar(((-1, -1), (1, -1), (1, 1), (-1, 1)), "t_min = 10\nt_max = 5\n"), "t_min (10 N) must be below t_max"),
]


@pytest.mark.parametrize("case, text, words", BAD_FILES, ids=[c[0] for c in BAD_FILES])
def test_a_bad_robot_file_is_one_line_naming_the_file_the_key_and_the_cause(tmp_path, capsys, case, text, words):
    from cddr_mj.cli.run import main

    f = tmp_path / f"{case}.toml"
    f.write_text(text)
    with pytest.raises(ConfigError, match=re.escape(words)) as exc:
        cddr_mj.config("step", robot=str(f))
    assert str(f) in str(exc.value)  # the file, then the key and the cause
    out = tmp_path / "runs"
    assert main(["step", "--robot", str(f), "--no-video", "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert words in err and str(f) in err and len(err.splitlines()) == 1
    assert _only_runs(out) == []


def test_the_library_robots_pass_the_checks():
    from cddr_mj.model.robot import check_geometry, library, load_robot

    for name in library():
        rob = load_robot(name)
        check_geometry(rob, name)
        assert rob.bounds_error(rob.home) is None


@pytest.mark.parametrize("offsets, words", [
    ([[0, 0.35], [0, 0.35], [0, -0.35], [0, -0.35]], "cables 2 and 3 have the same anchor"),  # all on y = 0
    ([[0.1, 0.35], [0.2, 0.35], [0, -0.35], [-0.1, -0.35]], "has rank 1 < 2"),  # all on y = 0, through home
])
def test_anchor_offsets_that_collapse_the_frame_are_refused(offsets, words, tmp_path, capsys):
    from cddr_mj.cli.run import main

    with pytest.raises(ConfigError, match=re.escape(words)):
        cddr_mj.config("step", anchor_offsets=offsets)
    assert main(["step", "--anchor-offsets", json.dumps(offsets), "--no-video", "--out", str(tmp_path)]) == 2
    assert "--anchor-offsets" in capsys.readouterr().err


@pytest.mark.parametrize("robot, flags, words", [
    ("ipanema1", ["--pretension", "700"], "t in [700, 720] N"),
    ("kntu", ["--pretension", "59"], "t in [59, 60] N"),
    ("cddr4", ["--force-limit", "0.6"], "t in [0.5, 0.6] N"),
])
def test_a_band_the_flags_make_infeasible_is_refused_before_simulating(robot, flags, words, tmp_path, capsys):
    """The check reads the band of this run's flags, not the robot file's (which holds)."""
    from cddr_mj.cli.run import main

    out = tmp_path / "runs"
    assert main(["square", "--robot", robot, *flags, "--duration", "2", "--no-video", "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert "wrench-feasible workspace" in err and words in err and len(err.splitlines()) == 1
    assert _only_runs(out) == []
    # the same robot with its own band runs (the refusal is the flags')
    cfg = cddr_mj.config("square", robot=robot, duration=0.2, plants=("physics",), controllers=("pi",))
    from cddr_mj.pipeline.experiment import validate

    validate(cfg)


def test_a_band_the_flags_make_empty_is_refused():
    with pytest.raises(ConfigError, match=r"--pretension \(60 N\) must be below --t-max and --force-limit \(60 N\)"):
        cddr_mj.config("step", robot="kntu", pretension=60.0)


# --- self-contained run directories ---------------------------------------------------------------
def test_a_run_directory_reads_its_own_copy_of_the_robot_file(tmp_path, monkeypatch, capsys):
    """Edit the file after the run, delete it, read the run from another directory after a
    relative --robot: load_run and report read the copy and the old values."""
    from cddr_mj.cli.report import main as report_main
    from cddr_mj.cli.run import main

    work = tmp_path / "work"
    work.mkdir()
    src = (ROOT / "models" / "robots" / "tri3.toml").read_text()
    (work / "mine.toml").write_text(src.replace("name = \"tri3\"", "name = \"mine\"").replace("kv = 100.0", "kv = 150.0"))
    monkeypatch.chdir(work)
    assert main(["step", "--robot", "mine.toml", "--duration", "1", "--no-video", "--no-figures", "--quiet",
                 "--controllers", "pi", "--out", "runs"]) == 0
    (run,) = [p for p in (work / "runs").iterdir() if p.is_dir()]
    rec = json.loads((run / "config.json").read_text())
    copy = run / rec["robot_file"]["copy"]
    assert copy.read_bytes() == (work / "mine.toml").read_bytes() and rec["robot_file"]["given"] == "mine.toml"
    assert rec["physics_resolved"]["kv"] == 150.0
    first = cddr_mj.load_run(run)
    (work / "mine.toml").write_text(src.replace("kv = 100.0", "kv = 999.0"))  # edited
    again = cddr_mj.load_run(run)
    assert again.config.physics.kv == 150.0 and again.metrics == first.metrics
    (work / "mine.toml").unlink()  # deleted
    monkeypatch.chdir(tmp_path)  # elsewhere: the relative --robot means nothing here
    again = cddr_mj.load_run(run)
    assert again.config.physics.kv == 150.0 and again.config.robot.geometry.name == "mine"
    (run / "index.html").unlink()
    assert report_main([str(run)]) == 0 and (run / "index.html").is_file()
    capsys.readouterr()
    # a library robot stays its name while the library's file is the copy
    lib = cddr_mj.config("step", duration=0.2, controllers=("pi",), plants=("kinematic",), video=False, figures=False)
    path = cddr_mj.run(lib).save(tmp_path / "lib")
    assert cddr_mj.load_run(path).config.robot.name == "cddr4" and (path / "robot" / "cddr4.toml").is_file()
    shutil.rmtree(path / "robot")
    with pytest.raises(ConfigError, match="copy of the robot file .* is missing"):
        cddr_mj.load_run(path)


def test_config_json_records_the_physics_step_the_run_used(tmp_path):
    from cddr_mj.pipeline.experiment import config_record

    cfg = cddr_mj.config("step", duration=0.2)
    rec = config_record(cfg)["physics_resolved"]
    assert rec["substeps"] == 2 and rec["physics_step"] == pytest.approx(0.0005)  # RK4 at 0.5 ms (Converged physics)
    rec = config_record(cddr_mj.config("step", duration=0.2, kv=200.0))["physics_resolved"]
    assert rec["substeps"] == 4 and rec["physics_step"] == pytest.approx(0.00025)
    rec = config_record(cddr_mj.config("step", duration=0.2, substeps=7))["physics_resolved"]
    assert rec["substeps"] == 7


def test_from_dict_refuses_unknown_keys():
    from cddr_mj.model.config import RunConfig

    with pytest.raises(ConfigError, match="unknown section 'bogus'"):
        RunConfig.from_dict({"bogus": 1})
    with pytest.raises(ConfigError, match="scenario has no field 'zz'"):
        RunConfig.from_dict({"scenario": {"kind": "step", "zz": 1}})
    with pytest.raises(ConfigError, match="a run's config is a table"):
        RunConfig.from_dict([])
    cfg = cddr_mj.config("square", robot="kntu")
    assert RunConfig.from_dict(cfg.to_dict()) == cfg


# --- every entry point as strict as run -------------------------------------------------------
def _study_dir(tmp_path: Path) -> Path:
    from cddr_mj.cli.study import main

    spec = tmp_path / "tiny.json"
    spec.write_text(json.dumps({"name": "tiny", "scenarios": ["step"], "controllers": ["pi"], "plants": ["kinematic"],
                                "duration": 0.5, "samples": 2, "uncertain": {"robot.mass": {"dist": "uniform",
                                                                                            "low": 0.09, "high": 0.11}}}))
    assert main([str(spec), "--workers", "1", "--quiet", "--out", str(tmp_path / "studies")]) == 0
    (d,) = [p for p in (tmp_path / "studies").iterdir() if p.is_dir()]
    return d


@pytest.fixture(scope="module")
def study_dir(tmp_path_factory):
    return _study_dir(tmp_path_factory.mktemp("study"))


@pytest.mark.parametrize("damage, words", [
    ([], "holds no study spec"),
    ({}, "holds no study spec"),
    ({"spec": {"bogus": 1}}, "study spec has no key 'bogus'"),
    ({"spec": {"scenarios": []}}, "scenarios is empty"),
    ({"spec": {"scenarios": "step"}}, "scenarios must be a list of names"),
    ({"spec": {"samples": "x"}}, "--samples must be a whole number"),
    ({"spec": {"uncertain": {"robot.mass": {"dist": "cauchy"}}}}, "dist must be one of"),
    ("not json", "no readable spec.json"),
    ({"spec": {"uncertain": {"robot.mass": {"dist": "uniform", "low": -2.0, "high": -1.0}}}}, "mass must be > 0"),
])
def test_an_edited_or_damaged_spec_is_one_line(study_dir, tmp_path, capsys, damage, words):
    from cddr_mj.cli.study import main

    d = tmp_path / "edited"
    shutil.copytree(study_dir, d)
    saved = json.loads((d / "spec.json").read_text())
    if isinstance(damage, dict) and "spec" in damage:
        damage = {**saved, "spec": {**saved["spec"], **damage["spec"]}}
    (d / "spec.json").write_text(damage if isinstance(damage, str) else json.dumps(damage))
    for argv in (["rerun", str(d), "0", "--out", str(tmp_path / "re")], ["--resume", str(d), "--quiet"]):
        assert main(argv) == 2
        err = capsys.readouterr().err.strip()
        assert words in err and len(err.splitlines()) == 1, err
    assert _only_runs(tmp_path / "re") == []


def test_study_rerun_reads_the_study_s_robot_copy_and_ends_a_failing_row_in_one_line(study_dir, tmp_path, capsys,
                                                                                     monkeypatch):
    from cddr_mj.sim import simulation
    from cddr_mj.cli.study import main

    assert (study_dir / "robot" / "cddr4.toml").is_file()
    assert main(["rerun", str(study_dir), "1", "--no-video", "--out", str(tmp_path / "ok")]) == 0
    capsys.readouterr()

    def broken(*a, **k):
        raise simulation.SimulationError("pi on kinematic stopped at t = 0.1 s: injected")

    monkeypatch.setattr("cddr_mj.pipeline.experiment.simulate", broken)
    assert main(["rerun", str(study_dir), "0", "--no-video", "--out", str(tmp_path / "bad")]) == 1
    err = capsys.readouterr().err.strip()
    (failed,) = list((tmp_path / "bad").iterdir())
    assert failed.name.endswith(".failed") and (failed / "error.txt").is_file()
    assert err == f"python -m cddr_mj.study rerun: run failed: pi on kinematic stopped at t = 0.1 s: injected ({failed} is kept)"


@pytest.mark.parametrize("argv, words", [
    (["robustness", "--scheduler", "notanaddress"], "is not a Dask scheduler address"),
    (["robustness", "--scheduler", "http://127.0.0.1:8786"], "is not a Dask scheduler address"),
    (["robustness", "--timeout", "-1"], "--timeout must be > 0 s"),
    (["robustness", "--timeout", "nan"], "--timeout must be a finite number"),
    (["robustness", "--workers", "0"], "--workers must be >= 1"),
])
def test_study_flags_are_checked_before_dask(argv, words, tmp_path, capsys):
    from cddr_mj.cli.study import main

    assert main([*argv, "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip()
    assert words in err and len(err.splitlines()) == 1
    assert _only_runs(tmp_path) == []


def test_workspace_refuses_non_finite_slices(capsys, tmp_path):
    from cddr_mj.cli.workspace import main

    for at, robot in (("theta=nan", "kntu"), ("z=inf", "ipanema1")):
        assert main(["--robot", robot, "--at", at, "--out", str(tmp_path)]) == 2
        err = capsys.readouterr().err.strip()
        assert "finite numbers" in err and len(err.splitlines()) == 1
    assert _only_runs(tmp_path) == []


def test_view_parses_inside_its_error_handling(capsys):
    from cddr_mj.cli.view import main

    assert main(["--speed", "nan", "step"]) == 2
    err = capsys.readouterr().err.strip()
    assert "--speed must be a finite number" in err and len(err.splitlines()) == 1


def test_a_bogus_mujoco_gl_is_bad_input(monkeypatch, capsys, tmp_path):
    from cddr_mj.cli.run import main

    monkeypatch.setenv("MUJOCO_GL", "bogus")
    assert main(["step", "--duration", "1", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip()
    assert "MUJOCO_GL=bogus is not a value MuJoCo takes" in err and len(err.splitlines()) == 1


def test_a_user_s_params_refusing_a_value_is_bad_input(capsys, tmp_path):
    from cddr_mj.cli.run import main

    assert main(["step", "--controllers", f"{ROOT}/examples/super_twisting.py:SuperTwisting", "--set", "stsmc.k1=-1",
                 "--no-video", "--duration", "1", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip()
    assert "k1 must be a finite number >= 0" in err and len(err.splitlines()) == 1


def test_an_internal_error_always_has_its_file(capsys, tmp_path):
    """A user's reference that raises: before this, 'traceback in the run's .failed/error.txt'
    named a file that did not exist. (Since issue 42 the line names the user's part: "plug-in
    failed", not "internal error".)"""
    from cddr_mj.cli.run import main

    ref = tmp_path / "boom.py"
    ref.write_text("class Boom:\n    name = 'boom'\n    def __init__(self, duration):\n        pass\n"
                   "    def __call__(self, t):\n        raise RuntimeError('my reference broke')\n")
    out = tmp_path / "runs"
    assert main(["custom", "--reference", f"{ref}:Boom", "--no-video", "--duration", "1", "--out", str(out)]) == 1
    err = capsys.readouterr().err.strip()
    assert "plug-in failed: your reference Boom raised RuntimeError" in err and "my reference broke" in err
    assert "internal error" not in err and len(err.splitlines()) == 1
    named = Path(re.search(r"traceback in (\S+error\.txt)", err).group(1))
    assert named.is_file() and "my reference broke" in named.read_text() and named.parent.name.endswith(".failed")


def test_the_env_checks_its_arguments_and_its_order():
    gym = pytest.importorskip("gymnasium")
    import cddr_mj.envs  # noqa: F401
    from cddr_mj.studies.envs import CableRobotEnv

    for kw, words in ((dict(reward_weights=(float("nan"), 1)), "reward_weights must be finite"),
                      (dict(reward_weights=(1,)), "reward_weights must be two numbers"),
                      (dict(width=0), "width must be a whole number of pixels"),
                      (dict(height=-3), "height must be a whole number of pixels"),
                      (dict(max_rate=float("inf")), "max_rate must be a finite number > 0")):
        with pytest.raises(ConfigError, match=re.escape(words)):
            CableRobotEnv(**kw)
    with pytest.raises(ConfigError, match="num_envs must be a whole number >= 1"):
        gym.make_vec("cddr_mj/CableRobot-v0", num_envs=0, vectorization_mode="vector_entry_point")
    env = CableRobotEnv(duration=0.2)
    with pytest.raises(gym.error.ResetNeeded, match="call reset"):
        env.step(np.zeros(4))
    env.reset(seed=0)
    with pytest.raises(ValueError, match="action must be 4 cable rates"):
        env.step(np.zeros(3))
    with pytest.raises(ValueError, match="action must be finite"):
        env.step(np.full(4, np.nan))
    assert env.step(np.zeros(4))[3] is False and env.step(np.zeros(4))[3] is True  # 2 samples: truncated
    with pytest.raises(gym.error.ResetNeeded, match="the episode ended at t = 0.2 s"):
        env.step(np.zeros(4))
    env.reset(seed=0)
    assert env.step(np.zeros(4))[3] is False  # a new episode


def test_study_rerun_s_command_word_for_word(study_dir, tmp_path, capsys, monkeypatch):
    """Its lines name `python -m cddr_mj.study rerun`, its help its arguments, its runs go to
    ./runs by default holding the row's controller and plant alone, with the figures and
    (without --no-video) the video of an ordinary run; called from Python it leaves the
    process's signal handling alone and draws no progress bars."""
    import signal
    import sys

    from cddr_mj.cli import study as study_cli
    from cddr_mj.cli.study import main, rerun_main
    from cddr_mj.sim.simulation import SimulationError

    assert main(["rerun", str(tmp_path / "nothing"), "0"]) == 2
    assert capsys.readouterr().err.strip() == (f"python -m cddr_mj.study rerun: error: rerun {tmp_path / 'nothing'}: "
                                               "not a study directory (no readable spec.json)")
    monkeypatch.setenv("COLUMNS", "100")
    assert main(["rerun", "--help"]) == 0
    assert capsys.readouterr().out == (
        "usage: python -m cddr_mj.study rerun [-h] [--out OUT] [--no-video] study_dir row\n\n"
        "python -m cddr_mj.study rerun STUDY_DIR ROW [--out DIR]: an ordinary run directory of one row (its\n"
        "config.json holds every applied value; its ISE equals the row's).\n\n"
        "positional arguments:\n"
        "  study_dir   a study directory (what python -m cddr_mj.study wrote)\n"
        "  row         the row's id (the `row` column)\n\n"
        "options:\n"
        "  -h, --help  show this help message and exit\n"
        "  --out OUT   where the run directory goes (default: runs)\n"
        "  --no-video  write no video\n")
    before = signal.getsignal(signal.SIGINT)
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(sys.stderr, "isatty", lambda: True)  # a terminal: progress bars would show
    assert rerun_main([str(study_dir), "1", "--no-video"]) == 0
    assert signal.getsignal(signal.SIGINT) is before
    (run,) = [p for p in (tmp_path / "runs").iterdir() if p.is_dir()]
    assert run.name.startswith(f"{study_dir.name}-row1")
    cfg = json.loads((run / "config.json").read_text())["config"]
    assert list(cfg["controller_params"]) == ["pi"] and list(cfg["plant_params"]) == ["kinematic"]
    assert cfg["output"]["video"]["enabled"] is False and not (run / "video.mp4").exists()
    assert cfg["output"]["figures"] is True and any(run.glob("*.png"))
    out = capsys.readouterr()
    assert re.fullmatch(r"row 1: pi on kinematic, ISE x \S+ \+ y \S+; wrote \S+\n", out.out) and out.err == ""
    assert main(["rerun", str(study_dir)]) == 2  # no row: argparse's own refusal, exit 2
    assert capsys.readouterr().err.splitlines()[-1].startswith("python -m cddr_mj.study rerun: error: ")

    def fails(*a, **k):  # a run that stops before it has a directory
        raise SimulationError("pi on kinematic: refused before the run")

    monkeypatch.setattr(study_cli, "run_execute", fails)
    assert main(["rerun", str(study_dir), "1", "--out", str(tmp_path / "none")]) == 1
    assert capsys.readouterr().err.strip() == "python -m cddr_mj.study rerun: run failed: pi on kinematic: refused before the run"


def test_a_rerun_row_holds_its_drawn_gains_and_plant_values(tmp_path, capsys):
    """A row whose sample drew PI's kp and the servos' kv: its rerun's config holds both, and
    its ISE is the row's."""
    from cddr_mj.cli.study import main
    from cddr_mj.studies.study import read_table

    spec = tmp_path / "gains.json"
    spec.write_text(json.dumps({"name": "gains", "scenarios": ["step"], "controllers": ["pi"], "plants": ["physics"],
                                "duration": 0.3, "samples": 2,
                                "uncertain": {"controller.pi.kp": {"dist": "uniform", "low": 0.5, "high": 2.0},
                                              "robot.kv": {"dist": "uniform", "low": 50.0, "high": 200.0}}}))
    assert main([str(spec), "--workers", "1", "--quiet", "--out", str(tmp_path / "studies")]) == 0
    (d,) = [p for p in (tmp_path / "studies").iterdir() if p.is_dir()]
    row = read_table(d).set_index("row").loc[1]
    assert main(["rerun", str(d), "1", "--out", str(tmp_path / "re")]) == 0
    capsys.readouterr()
    (run,) = [p for p in (tmp_path / "re").iterdir() if p.is_dir()]
    assert (run / "video.mp4").is_file()  # a physics row's rerun: an ordinary run directory, its video too
    cfg = json.loads((run / "config.json").read_text())["config"]
    assert cfg["controller_params"]["pi"]["kp"] == row["controller.pi.kp"] != 1.0
    assert cfg["plant_params"]["physics"]["kv"] == row["robot.kv"] != 100.0
    got = json.loads((run / "metrics.json").read_text())["runs"]["physics"]["pi"]["ise"]
    assert got["x"] == row["ise_x"] and got["y"] == row["ise_y"]


def test_a_saved_spec_s_batch_is_checked_and_defaults_to_4(study_dir, tmp_path):
    from cddr_mj.cli.study import saved_spec

    saved = json.loads((study_dir / "spec.json").read_text())
    for batch, ok in ((None, True), (1, True), (7, True), (0, False), (True, False), ("x", False)):
        d = tmp_path / f"b{batch}"
        shutil.copytree(study_dir, d)
        (d / "spec.json").write_text(json.dumps({k: v for k, v in saved.items() if k != "batch"} if batch is None
                                                else {**saved, "batch": batch}))
        if ok:
            assert saved_spec(d, "rerun")[0].get("batch", 4) == (4 if batch is None else batch)
        else:
            with pytest.raises(ConfigError) as exc:
                saved_spec(d, "rerun")
            assert str(exc.value) == f"rerun {d}: its spec.json: batch must be a whole number >= 1, got {batch!r}"


def test_a_rerun_runs_the_study_s_copy_of_a_user_s_robot_file(tmp_path, capsys):
    """The user's file changes after the study: the rerun still runs the copy (its ISE is the
    row's); a directory without a copy record (before 0.4) runs the file its spec names."""
    from cddr_mj.cli.study import main
    from cddr_mj.model.robot import library_file
    from cddr_mj.studies.study import read_table

    robot = tmp_path / "mytri.toml"
    text = library_file("tri3").read_text()
    robot.write_text(text)
    spec = tmp_path / "mine.json"
    spec.write_text(json.dumps({"name": "mine", "scenarios": ["step"], "controllers": ["pi"], "plants": ["kinematic"],
                                "duration": 0.5, "samples": 1, "robot": str(robot)}))
    assert main([str(spec), "--workers", "1", "--quiet", "--out", str(tmp_path / "studies")]) == 0
    (d,) = [p for p in (tmp_path / "studies").iterdir() if p.is_dir()]
    row = read_table(d).set_index("row").loc[0]

    def rerun(out):
        assert main(["rerun", str(d), "0", "--no-video", "--out", str(tmp_path / out)]) == 0
        capsys.readouterr()
        (run,) = [p for p in (tmp_path / out).iterdir() if p.is_dir()]
        return json.loads((run / "metrics.json").read_text())["runs"]["kinematic"]["pi"]["ise"]

    robot.write_text(text.replace("anchor = [0.0, 0.5, 0.0]", "anchor = [0.0, 0.6, 0.0]"))
    assert rerun("edited") == {"x": row["ise_x"], "y": row["ise_y"]}
    robot.write_text(text)
    saved = json.loads((d / "spec.json").read_text())
    saved.pop("robot_file")
    (d / "spec.json").write_text(json.dumps(saved))
    assert rerun("old") == {"x": row["ise_x"], "y": row["ise_y"]}
    robot.write_text(text.replace("anchor = [0.0, 0.5, 0.0]", "anchor = [0.0, 0.6, 0.0]"))
    assert rerun("old-edited") != {"x": row["ise_x"], "y": row["ise_y"]}  # no copy: the file as it is now


def test_an_old_study_directory_without_a_robot_names_the_paper_s(study_dir, tmp_path, capsys):
    """A spec.json with neither a robot nor a copy of its file (before 0.4): cddr4."""
    from cddr_mj.cli.study import main

    d = tmp_path / "old"
    shutil.copytree(study_dir, d)
    saved = json.loads((d / "spec.json").read_text())
    saved.pop("robot_file", None)
    saved["spec"].pop("robot", None)
    (d / "spec.json").write_text(json.dumps(saved))
    assert main(["rerun", str(d), "0", "--no-video", "--out", str(tmp_path / "re")]) == 0
    capsys.readouterr()
    (run,) = [p for p in (tmp_path / "re").iterdir() if p.is_dir()]
    assert json.loads((run / "config.json").read_text())["config"]["robot"]["name"] == "cddr4"
