"""The open architecture: every registered part conforms, a user's class from a file runs
through every path a built-in does, the CLI cannot drift from the dataclasses, the API
returns what it promises, and a non-editable install runs the physics plant."""

import dataclasses
import json
import os
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest

import cddr_mj
from cddr_mj.sim.simulation import at_own_period
from cddr_mj.core import flags
from cddr_mj.core.registry import controllers, plants, references
from cddr_mj.cli.run import main, parse, run_options

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"
ST = f"{EXAMPLES / 'super_twisting.py'}:SuperTwisting"
FAST = ["--duration", "2", "--no-video", "--no-figures", "--quiet"]

REFERENCE_ARGS = {  # what each built-in reference needs beyond its defaults
    "waypoints": dict(points=((0.1, 0.1), (-0.1, 0.0))),
}


def run_dirs(out: Path):
    return sorted(out.iterdir())


@pytest.fixture(scope="module")
def timed_file(tmp_path_factory):
    f = tmp_path_factory.mktemp("ref") / "pts.csv"
    f.write_text("t,x,y\n0,0.1,0\n1,0.1,0.1\n2,-0.05,0.1\n")
    return str(f)


def _ref_args(name, timed_file):
    return {"file": timed_file} if name == "timed" else REFERENCE_ARGS.get(name, {})


@pytest.mark.parametrize("plant", plants.names())
@pytest.mark.parametrize("reference", references.names())
@pytest.mark.parametrize("controller", controllers.names())
def test_every_registered_part_conforms(controller, reference, plant, timed_file):
    """Finite, deterministic, no warning, well-shaped record, metrics and labels. A controller
    that commands tensions runs on torque winches, and is refused by a plant that takes rates."""
    extra = {}
    if getattr(controllers.get(controller), "output", "") == "tensions":
        if not getattr(plants.get(plant), "forces", False):
            with pytest.raises(cddr_mj.ConfigError, match="takes cable rates"):
                cddr_mj.config(reference, duration=1.0, controllers=(controller,), plants=(plant,),
                               **_ref_args(reference, timed_file))
            return
        extra = {"winch": "torque"}
    cfg = cddr_mj.config(reference, duration=1.0, controllers=(controller,), plants=(plant,),
                         **_ref_args(reference, timed_file), **extra)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        a = cddr_mj.simulate(cfg, controller, plant)
        b = cddr_mj.simulate(cfg, controller, plant)
    r = a.record
    own = at_own_period(cfg, controller)  # the model-based controllers sample at 1 ms
    n, m = own.n_samples, cfg.n_samples * cfg.steps_per_sample + 1
    assert r.position.shape == (n, 2) and r.rates_cmd.shape == (n, 4) and r.position_dense.shape == (m, 2)
    for f in ("position", "error", "command", "rates_cmd", "position_dense", "lengths_dense", "rates_dense"):
        assert np.all(np.isfinite(getattr(r, f))), f
        np.testing.assert_array_equal(getattr(r, f), getattr(b.record, f))
    assert a.metrics() == b.metrics()
    assert all(np.isfinite(v) for v in a.metrics()["ise"].values())
    assert isinstance(controllers.label(controller), str) and len(controllers.color(controller)) == 4
    assert cddr_mj.controllers.get(controller).name == controller


def test_registries_carry_what_other_modules_need():
    for name in controllers.names():
        cls = controllers.get(name)
        assert dataclasses.is_dataclass(cls.Params)
        for gain, (lo, hi) in controllers.tunable(name).items():
            assert lo < hi and gain in {f.name for f in dataclasses.fields(cls.Params)}
    assert [n for n in plants.names() if getattr(plants.get(n), "ideal", False)] == ["kinematic"]


def test_no_module_lists_part_names_outside_its_registry():
    """Only the module that defines a part, the config defaults and the paper's own data
    name the built-ins in code (docstrings may show them in examples)."""
    import ast

    # bench.py measures named plants and names its benches after them
    allowed = {"controllers.py", "references.py", "plants.py", "config.py", "paperdata.py", "paper.py", "bench.py"}
    names = {*controllers.names(), *plants.names(), *references.names()}
    for path in (ROOT / "cddr_mj").glob("*.py"):
        if path.name in allowed:
            continue
        tree = ast.parse(path.read_text())
        docs = {id(n.value) for n in ast.walk(tree) if isinstance(n, ast.Expr) and isinstance(n.value, ast.Constant)}
        for node in ast.walk(tree):
            if isinstance(node, ast.Constant) and isinstance(node.value, str) and id(node) not in docs:
                assert node.value not in names, (path.name, node.lineno, node.value)


def test_cli_flags_match_the_dataclasses():
    """Every field with a flag parses to the field's default when absent and to the given
    value when present; the defaults live in the dataclasses only."""
    p = run_options()
    dests = {a.dest for a in p._actions}
    classes = [cddr_mj.config().__class__]
    from cddr_mj.model.config import OutputConfig, RobotConfig, ScenarioConfig, TimingConfig, VideoConfig

    classes = [ScenarioConfig, RobotConfig, TimingConfig, VideoConfig, OutputConfig]
    classes += [controllers.params_class(n) for n in controllers.names()]
    classes += [references.params_class(n) for n in references.names()]
    for flag, pairs in flags.flag_fields(classes).items():
        assert flags._dest(flag) in dests, flag
        for _, f in pairs:
            assert p.get_default(flags._dest(flag)) is None  # absent: the dataclass default applies
    cfg = parse_cfg(["square"])
    assert cfg == cddr_mj.config("square")
    cfg = parse_cfg(["square", "--lam", "0.7", "--kp", "3", "--fuzzy-points", "21", "--kv", "120", "--ts", "0.05",
                     "--center", "-0.05,0.02", "--set", "smc.k1=2", "--no-figures"])
    assert cfg.params_of("smc").lam == 0.7 and cfg.params_of("fuzzy_smc").lam == 0.7
    assert cfg.params_of("smc").k1 == 2.0 and cfg.params_of("fuzzy_smc").k1 == 1.0
    assert cfg.params_of("pi").kp == 3.0 and cfg.params_of("fuzzy_smc").output_points == 21
    assert cfg.physics.kv == 120.0 and cfg.timing.ts == 0.05 and cfg.scenario.params.center == (-0.05, 0.02)
    assert cfg.output.figures is False


def parse_cfg(argv):
    from cddr_mj.cli.run import config_from_args

    return config_from_args(parse(argv))


def test_params_file(tmp_path):
    f = tmp_path / "p.toml"
    f.write_text("[smc]\nlam = 0.9\n[pi]\nki = 0.0\n")
    cfg = parse_cfg(["step", "--params", str(f)])
    assert cfg.params_of("smc").lam == 0.9 and cfg.params_of("pi").ki == 0.0


def test_config_json_round_trip_and_round_one_layout():
    cfg = cddr_mj.config("waypoints", points=((0.1, 0.1),), kp=3.0, controllers=("pi", ST))
    again = cddr_mj.config.__module__ and type(cfg).from_dict(json.loads(json.dumps(cfg.to_dict())))
    assert again == cfg
    old = {"scenario": {"kind": "step", "duration": 5.0, "start": [0, 0], "target": [0.1, 0.2], "side": 0.4,
                        "center": [0, 0], "direction": "ccw", "waypoints": [], "speed": 0.01},
           "gains": {"kp": 5.0, "ki": 0.08, "lam": 0.5, "k1": 1.0, "delta": 0.1, "smc_switch": "sign",
                     "fuzzy_law": "sigmoid", "fuzzy_backend": "fast", "fuzzy_output_points": 101},
           "timing": {"ts": 0.1, "integral_rule": "trapezoid", "rtol": 1e-10, "atol": 1e-12},
           "video": {"enabled": False}, "controllers": ["pi", "smc"], "plants": ["kinematic"], "figures": False,
           "dense_every": 10}
    cfg = type(cfg).from_dict(old)
    assert cfg.params_of("pi").kp == 5.0 and cfg.params_of("smc").switch == "sign"
    assert cfg.params_of("smc").integral_rule == "trapezoid" and cfg.scenario.params.target == (0.1, 0.2)


def test_a_controller_from_a_file_runs_everywhere(tmp_path, capsys):
    """Its own label, colour, table column, figures, video; the built-ins' numbers unchanged."""
    code = main(["square", "--duration", "3", "--fps", "5", "--size", "160x120", "--controllers", f"pi,{ST}",
                 "--set", "stsmc.k2=0.2", "--out", str(tmp_path)])
    out = capsys.readouterr().out
    assert code == 0
    (d,) = run_dirs(tmp_path)
    m = json.loads((d / "metrics.json").read_text())
    assert set(m["runs"]["physics"]) == {"pi", "stsmc"} and "stsmc" in m["kinematic_vs_physics"]
    assert "| ST-SMC |" in out and "ST-SMC" in (d / "report.md").read_text()
    cfg = json.loads((d / "config.json").read_text())["config"]
    assert cfg["controller_params"]["stsmc"]["k2"] == 0.2
    for f in ("video.mp4", "xy_path.png", "tensions.png"):
        assert (d / f).stat().st_size > 0
    # the PI column equals a run without the user controller
    alone = cddr_mj.run(cddr_mj.config("square", duration=3, controllers=("pi",)))
    assert m["runs"]["physics"]["pi"]["ise"] == alone.metrics["physics"]["pi"]["ise"]
    # and the directory reloads, user class included
    back = cddr_mj.load_run(d)
    assert back.metrics == m["runs"] and back.records["physics"]["stsmc"].position.shape == (30, 2)


def test_a_controller_from_a_module_and_a_class(tmp_path, monkeypatch):
    monkeypatch.syspath_prepend(str(EXAMPLES))
    assert main(["step", *FAST, "--controllers", "super_twisting:SuperTwisting", "--plant", "kinematic",
                 "--out", str(tmp_path)]) == 0
    sys.path.insert(0, str(EXAMPLES))
    try:
        from super_twisting import SuperTwisting
    finally:
        sys.path.remove(str(EXAMPLES))
    res = cddr_mj.simulate(controller=SuperTwisting, plant="kinematic", scenario="step", duration=2.0)
    assert res.controller == "stsmc" and res.metrics()["ise"]["x"] > 0


def test_tune_a_user_controller(tmp_path, capsys):
    from cddr_mj.cli.run import main as run_main

    assert run_main(["tune", "step", "--controller", ST, "--gains", "k1,k2", "--grid", "2", "--max-evals", "2",
                     "--duration", "1", "--workers", "1", "--out", str(tmp_path)]) == 0
    got = capsys.readouterr()
    assert "best gains: k1 = " in got.out
    lines = got.err.splitlines()  # one progress line per evaluation: the 2 x 2 grid, then the search's
    assert lines[0].startswith("tune: evaluation 1 of at most 6, best ") and len(lines) >= 4
    assert run_main(["tune", "step", "--controller", ST, "--gains", "k1,k2", "--grid", "2", "--max-evals", "2",
                     "--duration", "1", "--workers", "1", "--quiet", "--out", str(tmp_path)]) == 0
    got = capsys.readouterr()
    assert got.err == "" and "best gains: k1 = " in got.out


def test_user_reference_and_plant(tmp_path):
    code = main(["custom", "--reference", f"{EXAMPLES / 'circle.py'}:Circle", "--set", "user_circle.radius=0.15",
                 "--plant", f"kinematic,{EXAMPLES / 'winch_lag.py'}:WinchLag", *FAST, "--out", str(tmp_path)])
    assert code == 0
    (d,) = run_dirs(tmp_path)
    m = json.loads((d / "metrics.json").read_text())
    assert m["scenario"] == "user_circle" and set(m["runs"]) == {"kinematic", "winch_lag"}
    assert "kinematic_vs_winch_lag" in m
    # the lagged winch strays from the ideal model, and more with a longer lag
    dev = []
    for tau in (0.01, 0.1):
        cfg = cddr_mj.config("step", duration=2.0, controllers=("smc",), plants=("kinematic", f"{EXAMPLES / 'winch_lag.py'}:WinchLag"),
                             params={"winch_lag": {"tau": tau}})
        dev.append(cddr_mj.run(cfg).comparisons[("kinematic", "winch_lag")]["smc"]["rms_deviation"])
    assert 0 < dev[0] < dev[1]


def test_timed_points_reference_follows_its_file(timed_file):
    res = cddr_mj.simulate(cddr_mj.config("timed", file=timed_file, duration=2.0), "pi", "kinematic")
    np.testing.assert_allclose(res.record.reference[10], [0.1, 0.1])
    np.testing.assert_allclose(res.record.reference_rate[10], [-0.15, 0.0])


@pytest.mark.parametrize("argv, words", [
    (["step", "--controllers", "nofile.py:X"], "no file"),
    (["step", "--controllers", "json:Nope"], "json has no 'Nope'"),
    (["step", "--set", "smc.nope=1"], "smc has no parameter 'nope'"),
    (["step", "--set", "lqr.k=1"], "none of the chosen"),
    (["step", "--set", "smc.lam=abc"], "smc.lam"),
    (["custom"], "custom needs --reference"),
    (["step", "--target", "-0.5,0"], "outside the workspace"),
])
def test_bad_plugins_and_parameters_are_one_line(tmp_path, capsys, argv, words):
    assert main([*argv, *FAST, "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert words in err and len(err.strip().splitlines()) == 1 and "Traceback" not in err
    assert not tmp_path.exists() or run_dirs(tmp_path) == []


def test_negative_values_after_an_option():
    cfg = parse_cfg(["step", "--target", "-0.2,0.1", "--start", "-0.05,-0.05"])
    assert cfg.scenario.params.target == (-0.2, 0.1) and cfg.scenario.start == (-0.05, -0.05)


def test_api_results(tmp_path):
    import matplotlib.figure

    res = cddr_mj.simulate(scenario="step", duration=2.0, controller="smc", plant="physics")
    df = res.to_dataframe()
    assert len(df) == 20 and {"t", "position_x", "error_y", "rate_cmd_4"} <= set(df.columns)
    assert len(res.dense_dataframe()) == 2001 and "tension_1" in res.dense_dataframe()
    for kind in ("xy", "time", "error", "tensions"):
        fig = res.plot(kind)
        assert isinstance(fig, matplotlib.figure.Figure)
    assert list(tmp_path.iterdir()) == []  # plotting saved nothing
    results = cddr_mj.run(scenario="step", duration=2.0, controllers=("pi", "smc"), enabled=False, figures=False)
    assert set(results.metrics_frame()["controller"]) == {"pi", "smc"}
    path = results.save(tmp_path)
    assert (path / "metrics.json").exists() and (path / "config.json").exists()
    back = cddr_mj.load_run(path)
    assert back.metrics == json.loads((path / "metrics.json").read_text())["runs"]
    np.testing.assert_array_equal(back.records["physics"]["pi"].position, results.records["physics"]["pi"].position)
    np.testing.assert_array_equal(back.records["physics"]["pi"].position_dense,
                                  results.records["physics"]["pi"].position_dense[::10])


def test_run_module_is_callable_like_the_api():
    import cddr_mj.run as run_module

    res = run_module(scenario="step", duration=1.0, controllers=("pi",), plants=("kinematic",))
    assert callable(run_module) and callable(cddr_mj.run)
    assert set(res.metrics["kinematic"]) == {"pi"}


@pytest.mark.slow
def test_a_wheel_without_the_checkout_runs_the_physics_plant(tmp_path):
    """pip wheel, install it elsewhere (no editable finder, no models/ beside it) and run
    the physics plant from another directory."""
    import shutil

    (tmp_path / "src").mkdir()
    src, wheel_dir, target = tmp_path / "src", tmp_path / "wheel", tmp_path / "site"
    for name in ("pyproject.toml", "README.md", "cddr_mj", "models"):  # build outside the checkout
        (shutil.copytree if (ROOT / name).is_dir() else shutil.copy)(ROOT / name, src / name)
    r = subprocess.run([sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", "-w", str(wheel_dir), str(src)],
                       capture_output=True, text=True, timeout=240)
    assert r.returncode == 0, r.stderr[-2000:]
    (whl,) = wheel_dir.glob("*.whl")
    r = subprocess.run([sys.executable, "-m", "pip", "install", "-q", "--no-deps", "--target", str(target), str(whl)],
                       capture_output=True, text=True, timeout=240)
    assert r.returncode == 0, r.stderr[-2000:]
    env = dict(os.environ, PYTHONPATH=str(target))
    work = tmp_path / "elsewhere"
    work.mkdir()
    r = subprocess.run([sys.executable, "-c", "import cddr_mj, cddr_mj.model.mjcf as m; print(cddr_mj.__file__); print(m.SCENE_XML)"],
                       cwd=work, env=env, capture_output=True, text=True, timeout=120)
    where, scene = r.stdout.split()
    assert where.startswith(str(target)) and scene.startswith(str(target)), r.stdout
    r = subprocess.run([sys.executable, "-c", "from cddr_mj.model.robot import field_library, library, robots_dir; "
                        "print(robots_dir()); print(','.join(library())); print(len(field_library()))"],
                       cwd=work, env=env, capture_output=True, text=True, timeout=120)
    lib_dir, names, field = r.stdout.split()
    assert lib_dir.startswith(str(target)) and {"cddr4", "kntu", "tri3", "suspended4", "ipanema1"} <= set(names.split(","))
    from cddr_mj.model.robot import field_library
    assert int(field) == len(field_library()) == 27  # the field's robots ship in the wheel too
    r = subprocess.run([sys.executable, "-m", "cddr_mj.run", "step", "--plant", "physics", "--duration", "1",
                        "--no-video", "--no-figures", "--quiet", "--out", "runs"], cwd=work, env=env,
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    (d,) = (work / "runs").iterdir()
    assert set(json.loads((d / "metrics.json").read_text())["runs"]) == {"physics"}


def test_examples_compare_script_runs():
    r = subprocess.run([sys.executable, str(EXAMPLES / "compare.py"), "--duration", "2"], capture_output=True,
                       text=True, timeout=300, cwd=ROOT)
    assert r.returncode == 0, r.stderr
    assert "stsmc" in r.stdout and "lowest ISE x, square on physics:" in r.stdout


def test_the_readme_python_snippet_runs_as_written_without_mujoco_gl(tmp_path, requires_gl):
    """The README's Python API block in a fresh interpreter whose environment has no
    MUJOCO_GL: `import cddr_mj` chooses the backend before MuJoCo is imported, so
    `results.save` writes its video."""
    import re

    text = (ROOT / "README.md").read_text()
    block = re.search(r"## Python API\n\n```python\n(.*?)```", text, re.S).group(1)
    assert "results.save(" in block
    env = {k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "PYOPENGL_PLATFORM", "CDDR_MJ_GL_DEFAULT")}
    code = block + "\nimport pathlib; p = pathlib.Path(path); print(p.name, (p / 'video.mp4').stat().st_size)\n"
    r = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, env=env, capture_output=True, text=True, timeout=280)
    assert r.returncode == 0, r.stderr[-3000:]
    name, size = r.stdout.split()[-2:]
    assert name.startswith("step-") and int(size) > 10_000


@pytest.mark.parametrize("module", ["cddr_mj.run", "cddr_mj.study", "cddr_mj.report", "cddr_mj.workspace",
                                    "cddr_mj.view", "cddr_mj.bench", "cddr_mj.tune"])
def test_every_documented_command_answers_help(module):
    """The commands README documents keep working (each gives its usage and exits 0)."""
    r = subprocess.run([sys.executable, "-m", module, "--help"], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr[-2000:]
    assert r.stdout.strip()


def test_every_exported_name_is_there():
    import cddr_mj.envs  # noqa: F401  registers the Gymnasium environment

    assert set(cddr_mj.__all__) >= {"config", "simulate", "run", "load_run", "SimulationResult", "Controller",
                                     "Observation", "ConfigError", "controllers", "references", "plants", "register"}
    for name in cddr_mj.__all__:
        assert hasattr(cddr_mj, name), name
    assert callable(cddr_mj.run) and cddr_mj.run.__name__ in ("run", "cddr_mj.run")


def test_every_field_with_choices_refuses_others_naming_its_flag():
    """One loop over the configs and every registered part's Params: a field whose option
    declares choices refuses another value, in one line naming its flag and the choices
    (config.check_choices: the one place those values are checked)."""
    import dataclasses

    from cddr_mj.model.config import OutputConfig, RobotConfig, ScenarioConfig, TimingConfig, VideoConfig
    from cddr_mj.core.registry import controllers as creg, plants as preg, references as rreg

    classes = [RobotConfig, ScenarioConfig, TimingConfig, VideoConfig, OutputConfig]
    classes += [reg.params_class(n) for reg in (creg, preg, rreg) for n in reg.names()]
    seen = 0
    for cls in {c for c in classes if c is not None}:
        base = {"file": "x.csv"} if "file" in {f.name for f in dataclasses.fields(cls)} else {}
        for f in dataclasses.fields(cls):
            choices = f.metadata.get("choices")
            if not choices:
                continue
            with pytest.raises(cddr_mj.ConfigError) as exc:
                cls(**{**base, f.name: "bogus"})
            assert str(exc.value) == f"{f.metadata['flag']} must be one of {', '.join(choices)}, got 'bogus'"
            seen += 1
    assert seen >= 10  # plane, tension method, integrator, winch, layout, renderer, switch, law, backend, rule, direction


# the libraries a function may import for itself: heavy and optional (README, Layout)
LATE_IMPORTS = {"matplotlib", "cv2", "dask", "skfuzzy", "selenium"}


def _function_local_imports():
    """(module, line, top-level package) of every import statement inside a function of cddr_mj."""
    import ast

    found = []
    for path in sorted(Path(cddr_mj.__file__).parent.rglob("*.py")):
        tree = ast.parse(path.read_text())
        for fn in ast.walk(tree):
            if isinstance(fn, (ast.FunctionDef, ast.AsyncFunctionDef)):
                for node in ast.walk(fn):
                    if isinstance(node, ast.Import):
                        found += [(path.name, node.lineno, a.name.split(".")[0]) for a in node.names]
                    elif isinstance(node, ast.ImportFrom):
                        found.append((path.name, node.lineno, "." if node.level else node.module.split(".")[0]))
    return found


def test_function_local_imports_are_few_and_only_of_heavy_optional_libraries():
    found = _function_local_imports()
    assert len(found) <= 30, found
    assert {lib for _, _, lib in found} <= LATE_IMPORTS, [f for f in found if f[2] not in LATE_IMPORTS]


def test_the_commands_load_no_heavy_library_before_they_run():
    """MuJoCo must wait for the GL choice, and nothing heavy is paid for --help: importing the
    package and every command module loads none of them (cddr_mj.core.lazy stands in)."""
    code = ("import sys, cddr_mj, cddr_mj.run, cddr_mj.study, cddr_mj.report, cddr_mj.workspace, cddr_mj.view, "
            "cddr_mj.bench, cddr_mj.tune\n"
            "print(sorted(m for m in ('mujoco', 'pandas', 'scipy', 'skfuzzy', 'matplotlib', 'cv2', 'dask', 'pyarrow') "
            "if m in sys.modules))")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr[-2000:]
    assert r.stdout.strip() == "[]"


def test_a_lazy_module_reads_the_real_one():
    from cddr_mj.core.lazy import LazyModule, mujoco

    import mujoco as real

    assert mujoco.MjModel is real.MjModel and mujoco.mj_step is real.mj_step
    assert LazyModule("json").dumps([1]) == "[1]"
    with pytest.raises(AttributeError, match="on the module"):
        mujoco.MjModel = None
    with pytest.raises(ModuleNotFoundError):
        LazyModule("no_such_module_here").anything


def test_every_subpackage_is_in_the_layers_contract_and_readme():
    """Each subpackage of cddr_mj has its line in pyproject's layers and in the docs' Layout."""
    import tomllib

    root = Path(cddr_mj.__file__).parent
    subs = sorted(p.parent.name for p in root.glob("*/__init__.py"))
    layers = tomllib.loads((root.parent / "pyproject.toml").read_text())["tool"]["importlinter"]["contracts"][0]["layers"]
    listed = {name.strip() for line in layers for name in line.split("|")}
    readme = (root.parent / "docs" / "contributing.md").read_text()
    for s in subs:
        assert f"cddr_mj.{s}" in listed, s
        assert f"| `{s}` |" in readme, s


def test_the_physics_plant_owns_its_params_and_old_flags_and_configs_keep_working():
    from cddr_mj.core.errors import ConfigError
    from cddr_mj.model.config import PhysicsParams, RobotConfig, RunConfig
    from cddr_mj.model.robot import load_robot
    from cddr_mj.sim.plants import PhysicsPlant

    assert PhysicsPlant.Params is PhysicsParams and plants.params_class("physics") is PhysicsParams
    assert {f.name for f in dataclasses.fields(RobotConfig)} == {"name", "anchors", "mass", "timestep", "anchor_margin",
                                                                 "plane", "anchor_offsets"}
    # version 0.3.0's flags, now the physics plant's; --set and the API reach the same fields
    cfg = parse_cfg(["step", "--kv", "150", "--pretension", "0.8", "--winch-friction", "0.1", "--integrator", "implicit"])
    assert cfg.plant_params["physics"] == PhysicsParams(kv=150.0, pretension=0.8, winch_friction=0.1,
                                                        integrator="implicit")
    assert cfg.physics.kv == 150.0 and cfg.physics.mass == 0.1 and cfg.physics.t_high == 50.0  # the robot's own
    assert parse_cfg(["step", "--set", "physics.kv=150"]).physics.kv == 150.0
    assert cddr_mj.config("step", kv=150.0).plant_params["physics"].kv == 150.0
    with pytest.raises(ConfigError, match="--kv sets a parameter of physics"):
        parse_cfg(["step", "--plant", "kinematic", "--kv", "150"])
    # a version 0.3.0 config.json kept them in robot: read into the physics plant's Params
    new = cddr_mj.config("step", kv=150.0, pretension=0.8, duration=2.0)
    old = json.loads(json.dumps(new.to_dict()))
    from cddr_mj.model.config import PHYSICS_FIELDS

    old["robot"].update({k: v for k, v in dataclasses.asdict(new.physics).items() if k in PHYSICS_FIELDS})
    del old["plant_params"]["physics"]
    again = RunConfig.from_dict(old)
    assert again.physics == new.physics and again.plant_params["physics"].kv == 150.0
    np.testing.assert_array_equal(cddr_mj.simulate(again, "pi", "physics").record.position,
                                  cddr_mj.simulate(new, "pi", "physics").record.position)
    old["plants"] = ["kinematic"]  # where no plant took them they changed nothing: dropped
    assert set(RunConfig.from_dict(old).plant_params) == {"kinematic"}
    # config.json keeps None (the robot's value) and, beside the config, the values resolved
    from cddr_mj.pipeline.experiment import config_record

    rec = config_record(cddr_mj.config("step", robot="kntu"))
    assert rec["config"]["plant_params"]["physics"]["kv"] is None
    assert rec["physics_resolved"]["t_max"] == load_robot("kntu").t_max and rec["physics_resolved"]["kv"] > 0
    # refused against the robot, in one line
    with pytest.raises(ConfigError, match="--plane vertical needs --pretension > 0"):
        cddr_mj.config("step", plane="vertical", pretension=0.0)


def test_code_the_package_hands_to_child_processes_names_real_modules():
    """Strings of code (python -c, entry points) name modules and attributes that exist: a
    moved module must not leave a child importing its old place."""
    import ast
    import importlib
    import re

    seen = 0
    for path in sorted(Path(cddr_mj.__file__).parent.rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Constant) and isinstance(node.value, str):
                for mod, names in re.findall(r"from (cddr_mj[\w.]*) import ([\w, ]+)", node.value):
                    m = importlib.import_module(mod)
                    for n in names.split(","):
                        assert hasattr(m, n.strip()), (path.name, mod, n)
                    seen += 1
                for mod, attr in re.findall(r"\b(cddr_mj[\w.]*):(\w+)", node.value):
                    assert hasattr(importlib.import_module(mod), attr), (path.name, mod, attr)
                    seen += 1
    assert seen >= 3  # bench's memory child, the Gymnasium entry points


def test_a_user_s_class_may_not_shadow_a_built_in(tmp_path, capsys):
    """A user's reference named like a built-in (`circle`) would replace it for the rest of
    the process: refused in one line, and the built-in stays."""
    f = tmp_path / "mine.py"
    f.write_text((EXAMPLES / "circle.py").read_text().replace('name = "user_circle"', 'name = "circle"'))
    assert main(["custom", "--reference", f"{f}:Circle", *FAST, "--out", str(tmp_path / "o")]) == 2
    assert "the name of a built-in reference" in capsys.readouterr().err
    assert references.get("circle").__module__ == "cddr_mj.control.references"
