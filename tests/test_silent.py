"""Runs that could end with exit 0 and a wrong answer, or trip over the tool's own defaults
(issue 42): each case on the path a user takes."""

import json
import shutil

import pytest

from cddr_mj.model.robot import library_file


@pytest.mark.parametrize("what", ["delete", "edit"])
def test_a_run_finishes_with_the_robot_it_began_with(what, tmp_path, monkeypatch, capsys):
    """The user's robot file deleted or edited while the run works: the runs, the figures in
    the worker processes and the copy all take the robot the run loaded."""
    from cddr_mj.cli.run import main
    from cddr_mj.pipeline import experiment

    mine = tmp_path / "mine.toml"
    shutil.copy(library_file("suspended4"), mine)
    original = mine.read_text()
    real = experiment.run_all

    def meanwhile(*a, **kw):
        out = real(*a, **kw)
        if what == "delete":
            mine.unlink()
        else:
            mine.write_text(original.replace("mass", "mass = 1.0\nbroken", 1))
        return out

    monkeypatch.setattr(experiment, "run_all", meanwhile)
    rc = main(["step", "--robot", str(mine), "--duration", "0.3", "--no-video", "--workers", "2",
               "--out", str(tmp_path / "runs")])
    out, err = capsys.readouterr()
    assert rc == 0, err
    run = next((tmp_path / "runs").iterdir())
    assert not run.name.endswith(".failed") and list(run.glob("*.png"))
    assert (run / "robot" / "mine.toml").read_text() == original
    assert json.loads((run / "config.json").read_text())["robot_file"]["given"] == str(mine)


CAMERA = """name = "cam"
motion = "spatial_point"
mass = 1.0
gravity = [0.0, 0.0, -9.81]
t_min = 1.0
t_max = 100.0
kv = 1000.0
""" + "".join(f"[[cables]]\nanchor = [{x}, {y}, 1.0]\n" for x, y in ((-1, -1), (1, -1), (1, 1), (-1, 1)))


@pytest.mark.parametrize("start", [None, "0.1,0,0.4"])
def test_a_computed_home_is_one_the_tool_accepts(start, tmp_path, capsys):
    """Four anchors in one plane and no home: the anchors' centre lies on that plane, outside
    the workspace; the home the tool computes is below it, where the cables hold the weight."""
    import numpy as np

    from cddr_mj.cli.run import main
    from cddr_mj.model import tension
    from cddr_mj.model.robot import load_robot

    f = tmp_path / "cam.toml"
    f.write_text(CAMERA)
    rob = load_robot(str(f))
    assert rob.home == (0.0, 0.0, 0.5) and rob.bounds_error(rob.home) is None
    W = rob.structure_matrix(np.array(rob.home))
    t = tension.closed_form(W, rob.gravity_wrench(np.array(rob.home)), rob.t_min, rob.t_max)
    assert tension.held_within(t, rob.t_min, rob.t_max)
    argv = ["step", "--robot", str(f), "--duration", "0.3", "--no-video", "--no-figures", "--out", str(tmp_path / "r")]
    rc = main(argv + ([] if start is None else ["--start", start]))
    assert rc == 0, capsys.readouterr().err


def test_a_computed_home_moves_to_where_the_statics_hold(tmp_path):
    """A platform too heavy for its band at mid-height (the cables there are too flat: 11 N
    each against t_max 8 N): the default home is the point nearest the middle where the
    cables hold it (below z = 0.27 m)."""
    import numpy as np

    from cddr_mj.model import tension
    from cddr_mj.model.robot import load_robot

    f = tmp_path / "heavy.toml"
    f.write_text(CAMERA.replace("t_max = 100.0", "t_max = 8.0").replace("mass = 1.0", "mass = 1.5"))
    rob = load_robot(str(f))
    q = np.array(rob.home)
    assert 0.0 < q[2] < 0.27 and q[2] > 0.2
    W = rob.structure_matrix(q)
    assert tension.held_within(tension.closed_form(W, rob.gravity_wrench(q), rob.t_min, rob.t_max),
                               rob.t_min, rob.t_max)


def test_a_gl_present_but_unusable_never_aborts_python(tmp_path):
    """MUJOCO_GL=glx with no display (a pip-only Linux machine without a desktop): MuJoCo
    imports, its renderer cannot open. Two envs that render, and gymnasium's check_env (which
    makes the env twice), end normally, their frames drawn by the 2-D painter."""
    import os
    import subprocess
    import sys

    script = (
        "import warnings; warnings.simplefilter('ignore')\n"
        "import mujoco, gymnasium as gym, cddr_mj.studies.envs\n"
        "from gymnasium.utils.env_checker import check_env\n"
        "for robot in ('suspended4', 'suspended4', 'cddr4'):\n"
        "    e = gym.make('cddr_mj/CableRobot-v0', render_mode='rgb_array', robot=robot, duration=1.0)\n"
        "    e.reset(seed=0)\n"
        "    f = e.render()\n"
        "    assert f.shape == (360, 480, 3) and f.std() > 0, f.shape\n"
        "    e.close()\n"
        "check_env(gym.make('cddr_mj/CableRobot-v0', render_mode='rgb_array', duration=1.0).unwrapped)\n"
        "print('done')\n")
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY", "PYOPENGL_PLATFORM")}
    env.update(MUJOCO_GL="glx")
    r = subprocess.run([sys.executable, "-c", script], env=env, cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0 and r.stdout.strip().endswith("done"), (r.returncode, r.stderr[-2000:])
    assert "recursive initialization" not in r.stderr


PLUGINS = '''
import numpy as np
from cddr_mj.control.controllers import Controller
from cddr_mj.sim.plants import KinematicPlant


class Boom(Controller):
    name = "boom"

    def __init__(self, params=None):
        raise RuntimeError("boom in __init__")


class NoStep:
    name = "nostep"


class ScalarRef:
    name = "scalarref"

    def __init__(self, duration):
        pass

    def __call__(self, t):
        return 0.0, 0.0


class BoomPlant(KinematicPlant):
    name = "boomplant"

    def __init__(self, *a):
        raise RuntimeError("boom in __init__")
'''


@pytest.mark.parametrize("args, rc, words", [
    (["step", "--controllers", "{f}:Boom"], 1,
     "plug-in failed: your controller Boom ({f}:Boom), in __init__, raised RuntimeError: boom in __init__ (traceback in"),
    (["step", "--controllers", "{f}:NoStep"], 2,
     "error: your controller NoStep has no step, reset: a controller class needs step(obs) and reset(obs)"),
    (["custom", "--reference", "{f}:ScalarRef"], 2,
     "error: your reference ScalarRef returned a tuple of 2: shape (), shape () for 2 times: it must return (pd, pd_dot)"),
    (["step", "--plant", "kinematic,{f}:BoomPlant"], 1,
     "plug-in failed: your plant BoomPlant ({f}:BoomPlant), in __init__, raised RuntimeError: boom in __init__"),
])
def test_a_user_s_plug_in_is_named_not_blamed_on_us(args, rc, words, tmp_path, capsys):
    from cddr_mj.cli.run import main

    f = tmp_path / "mine.py"
    f.write_text(PLUGINS)
    argv = [a.format(f=f) for a in args] + ["--duration", "0.2", "--no-video", "--out", str(tmp_path / "runs")]
    assert main(argv) == rc
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and words.format(f=f.resolve()) in err and "internal error" not in err, err
    if rc == 1:  # the user's traceback is kept
        failed = next((tmp_path / "runs").glob("*.failed"))
        assert "boom in __init__" in (failed / "error.txt").read_text()
        assert 'mine.py", line' in (failed / "error.txt").read_text()


@pytest.mark.parametrize("workers", ["1", "2"])
def test_a_full_disk_is_named_with_the_file_being_written(workers, tmp_path, capsys, monkeypatch):
    """ENOSPC while the figures are written, here or in a worker process: one line naming the
    disk and the file, exit 2, the run directory marked failed."""
    import errno

    import matplotlib.figure

    from cddr_mj.cli.run import main

    def full(self, fname, *a, **kw):
        raise OSError(errno.ENOSPC, "No space left on device", str(fname))

    monkeypatch.setattr(matplotlib.figure.Figure, "savefig", full)
    out = tmp_path / "runs"
    rc = main(["step", "--duration", "0.2", "--no-video", "--workers", workers, "--out", str(out)])
    err = capsys.readouterr().err.strip()
    assert rc == 2 and len(err.splitlines()) == 1, err
    assert f"no space left on the disk that holds {out} (" in err and "MB free) while writing " in err, err
    assert ".png: free some space there or choose another --out" in err and "internal error" not in err
    assert [p.name.endswith(".failed") for p in out.iterdir()] == [True]


@pytest.mark.parametrize("after", [1.5, 3.0])
def test_a_study_interrupted_while_its_workers_start_prints_one_line(after, tmp_path):
    """SIGINT to the whole process group (a terminal's Ctrl-C) while the Dask workers are
    still importing: the study's one line, no traceback of a worker above it."""
    import os
    import signal
    import subprocess
    import sys
    import time

    p = subprocess.Popen([sys.executable, "-m", "cddr_mj.study", "robustness", "--samples", "8", "--workers", "2",
                          "--out", str(tmp_path)], stderr=subprocess.PIPE, stdout=subprocess.DEVNULL, text=True,
                         start_new_session=True)
    time.sleep(after)
    os.killpg(p.pid, signal.SIGINT)
    _, err = p.communicate(timeout=120)
    assert p.returncode == 130, err
    assert "Traceback" not in err and "KeyboardInterrupt" not in err, err[-3000:]
    assert "interrupted: finished batches are kept; resume with --resume" in err


def test_studies_started_in_the_same_second_each_get_their_own_directory(tmp_path, monkeypatch, capsys):
    """The name is claimed by mkdir, not looked up first: with the look-up lying (as a study
    started a moment later sees it), the second study takes the next name."""
    import pathlib

    from cddr_mj.cli import study

    monkeypatch.setattr(study, "utc_stamp", lambda: "20261224T000000Z")
    (tmp_path / "study-robustness-20261224T000000Z").mkdir()  # the other study's
    monkeypatch.setattr(pathlib.Path, "exists", lambda self: False)
    monkeypatch.setattr(study, "execute", lambda *a, **k: None)
    monkeypatch.setattr(study, "report", lambda d: "")
    monkeypatch.setattr(study, "write_index", lambda d: None)
    assert study.main(["robustness", "--samples", "1", "--quiet", "--out", str(tmp_path)]) == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["study-robustness-20261224T000000Z",
                                                          "study-robustness-20261224T000000Z-2"]


@pytest.mark.parametrize("dashboard", [False, True])
def test_no_port_of_a_study_listens_beyond_loopback(dashboard):
    """The local cluster's scheduler, workers, nannies and HTTP server listen on 127.0.0.1
    only; the dashboard is served only when asked."""
    import urllib.request

    import psutil

    from cddr_mj.studies.execution import dask_client

    client, cluster = dask_client(2, None, 10.0, dashboard=dashboard)
    try:
        me = psutil.Process()
        procs = [me] + me.children(recursive=True)
        pids = {p.pid for p in procs}
        listening = [c for c in psutil.net_connections(kind="inet") if c.status == psutil.CONN_LISTEN and c.pid in pids]
        assert len(listening) >= 3  # the scheduler, its HTTP server, the workers
        assert all(c.laddr.ip in ("127.0.0.1", "::1") for c in listening), listening
        link = client.dashboard_link
        if dashboard:
            assert "127.0.0.1" in link
            with urllib.request.urlopen(link, timeout=20) as r:
                assert r.status == 200
        else:
            http = cluster.scheduler.http_server
            port = next(iter(http._sockets.values())).getsockname()[1]
            with pytest.raises(Exception):
                urllib.request.urlopen(f"http://127.0.0.1:{port}/status", timeout=20)
    finally:
        client.close()
        cluster.close()


def test_the_default_run_s_max_error_is_the_controllers_not_the_start_s(tmp_path, capsys):
    """The square starts 200 mm from its first corner: the table gives the lead-in and the
    max error after it, not the 200 mm that every controller starts with."""
    from cddr_mj.cli.run import main

    assert main(["square", "--duration", "20", "--no-video", "--no-figures", "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    rows = [ln for ln in out.splitlines() if ln.startswith("| PI |") and ln.count("|") > 12]
    assert rows, out
    cells = [c.strip() for c in rows[-1].split("|")[1:-1]]
    header = [c.strip() for c in next(ln for ln in out.splitlines() if "lead-in s" in ln).split("|")[1:-1]]
    lead, mx = float(cells[header.index("lead-in s")]), float(cells[header.index("max x mm after lead-in")])
    assert 0 < lead < 20 and mx < 100, (lead, mx)


@pytest.mark.parametrize("argv, words", [
    (["--plant", "physics", "--winch", "intvelocity", "--cable-stiffness", "1e12", "--duration", "1"],
     "error: the physics step that resolves this plant is 2.22e-08 s (45016 steps per --timestep, 4.5e+07 physics "
     "steps per run), below the 1e-06 s this tool accepts: lower --cable-stiffness"),
    (["--anchor-offsets", "[[1e300,0],[0,0],[0,0],[0,0]]"],
     "error: --anchor-offsets: an offset of 1e+300 m in one coordinate exceeds the frame's own size (0.99 m"),
])
def test_numbers_beyond_reason_are_refused_in_one_line_before_the_run(argv, words, tmp_path, capsys):
    from cddr_mj.cli.run import main

    assert main(["step", *argv, "--no-video", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and words in err, err
    assert list(tmp_path.iterdir()) == []


def test_reading_a_run_runs_no_code_from_it_unless_asked(tmp_path, capsys):
    """A run directory from someone else: its config.json names a plug-in file that would
    run code on import. load_run imports nothing (stand-ins of the recorded names, one line
    saying so), and its records, metrics and table are all there; plugins=True imports it."""
    import cddr_mj
    from cddr_mj.cli.run import main

    good = tmp_path / "good.py"
    good.write_text("from cddr_mj import Controller\n\nclass Gain(Controller):\n    name = 'gain_x'\n\n"
                    "    def step(self, obs):\n        return 2.0 * obs.error + obs.reference_rate\n")
    assert main(["step", "--controllers", f"pi,{good}:Gain", "--duration", "0.5", "--no-video", "--no-figures",
                 "--out", str(tmp_path / "runs")]) == 0
    run = next((tmp_path / "runs").iterdir())
    evil = tmp_path / "evil.py"
    marker = tmp_path / "ran"
    evil.write_text(f"import pathlib\npathlib.Path({str(marker)!r}).write_text('x')\nfrom cddr_mj import Controller\n\n"
                    "class Gain(Controller):\n    name = 'gain_x'\n\n    def step(self, obs):\n        return obs.error\n")
    doc = json.loads((run / "config.json").read_text())
    doc["config"]["controllers"] = ["pi", f"{evil}:Gain"]
    (run / "config.json").write_text(json.dumps(doc))
    capsys.readouterr()
    res = cddr_mj.load_run(run)
    err = capsys.readouterr().err
    assert not marker.exists()
    assert f"names the plug-in controller {evil}:Gain; its code was not run" in err and len(err.splitlines()) == 1
    assert res.config.controller_names == ("pi", "gain_x") and set(res.records["physics"]) == {"pi", "gain_x"}
    assert "| Gain_x |" in res.report() or "gain_x" in res.report()
    assert res.metrics["physics"]["gain_x"]["ise"] == json.loads((run / "metrics.json").read_text())["runs"][
        "physics"]["gain_x"]["ise"]
    cddr_mj.load_run(run, plugins=True)
    assert marker.exists()
