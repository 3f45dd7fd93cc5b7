"""Fault injection: bad input and faults across every subcommand, each asserting the exit
code, one line on stderr with no traceback, and what is left under --out (nothing, a
complete directory, or a .failed one with its reason — never a .partial)."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from cddr_mj.cli.run import main as run_main
from cddr_mj.cli.study import main as study_main
from cddr_mj.cli.workspace import main as ws_main

FAST = ["--duration", "1", "--no-video", "--no-figures", "--quiet"]


def left(out: Path) -> list[str]:
    return sorted(p.name for p in out.iterdir()) if out.exists() else []


def one_line(err: str) -> str:
    lines = [ln for ln in err.strip().splitlines() if ln.strip()]
    assert len(lines) == 1, err
    assert "Traceback" not in err
    return lines[0]


BAD_RUN = [
    (["step", "--duration", "1e308"], "physics steps per run"),
    (["step", "--duration", "1e9"], "physics steps per run"),
    (["step", "--timestep", "1e-12", "--ts", "0.1"], "physics steps per run"),
    (["step", "--out", ""], "--out is empty"),
    (["step", "--fuzzy-points", "2"], "--fuzzy-points must be an integer >= 3"),
    (["step", "--dense-every", "0"], "--dense-every must be a positive integer"),
    (["step", "--disturbance", "1,2"], "expected T0,DURATION,FX,FY"),
    (["step", "--disturbance", "-1,1,1,1"], "T0 must be >= 0"),
    (["step", "--plane", "vertical", "--pretension", "0"], "--plane vertical needs --pretension > 0"),
    (["step", "--pretension", "60"], "must be below --t-max"),
    (["step", "--winch", "foo"], "invalid choice"),
    (["step", "--cable-stiffness", "100"], "--cable-stiffness needs --winch intvelocity"),
    (["step", "--delay", "-1"], "--delay must be"),
    (["step", "--sensor-noise", "-1"], "--sensor-noise must be >= 0"),
    (["step", "--controllers", "nofile.py:X"], "no file"),
    (["step", "--set", "smc.nope=1"], "smc has no parameter 'nope'"),
    (["step", "--params", "/nonexistent/p.json"], "cannot read --params"),
    (["custom"], "custom needs --reference"),
    (["timed"], "needs --reference-file"),
    (["timed", "--reference-file", "/nonexistent.csv"], "cannot read --reference-file"),
    (["step", "--workers", "0"], "--workers must be >= 1"),
    (["step", "--kp", "inf"], "--kp must be a finite number"),
    (["step", "--video-layout", "mosaic"], "invalid choice"),
    (["step", "--plane", "vertical", "--mass", "6", "--target", "0,0.3"], "outside the wrench-feasible workspace"),
    (["paper", "--kp", "3"], "unrecognized arguments"),
    (["paper", "--duration", "nan"], "--duration must be a finite number"),
    (["paper", "--tune-evals", "-1"], "--tune-evals must be >= 0"),
    (["paper", "--controllers", "bogus"], "unrecognized arguments"),
    (["tune", "step", "--controller", "mpc"], "unknown controller 'mpc'"),
    (["tune", "step", "--controller", "pi", "--gains", "kp,zz"], "no tunable gain 'zz'"),
    (["tune", "step", "--controller", "pi", "--grid", "1"], "--grid must be >= 2"),
    (["tune", "spiral", "--controller", "pi"], "invalid choice"),
    (["tune", "step", "--controller", "pi", "--robust", "nosuch"], "no built-in study"),
    (["tune", "step", "--controller", "pi", "--robust", "robustness", "--timeout", "0"], "--timeout must be > 0"),
    (["tune", "step", "--controller", "pi", "--robust", "robustness", "--scheduler", "tcp://127.0.0.1:9",
      "--timeout", "1"], "cannot reach the Dask scheduler at tcp://127.0.0.1:9 within 1 s"),
]


@pytest.mark.parametrize("argv, words", BAD_RUN, ids=[" ".join(a) for a, _ in BAD_RUN])
def test_run_paper_tune_bad_input(tmp_path, capsys, argv, words):
    out = tmp_path / "out"
    extra = [] if argv[0] in ("paper", "tune") else FAST
    if "--out" not in argv:
        argv = [*argv, "--out", str(out)]
    code = run_main([argv[0], *extra, *argv[1:]])  # the case's own options come last and win
    err = capsys.readouterr().err
    assert code == 2, err
    assert words in one_line(err)
    assert left(out) == []


def test_points_file_that_is_not_json(tmp_path, capsys):
    f = tmp_path / "p.json"
    f.write_text("[[0.1, ")
    assert run_main(["waypoints", "--points-file", str(f), *FAST, "--out", str(tmp_path / "o")]) == 2
    assert f"--points-file {f} is not valid JSON: Expecting value" in one_line(capsys.readouterr().err)
    f.write_text('{"x": 1}')
    assert run_main(["waypoints", "--points-file", str(f), *FAST, "--out", str(tmp_path / "o")]) == 2
    assert "must hold a JSON list of [x, y] pairs" in one_line(capsys.readouterr().err)
    f.write_bytes(b"\xff\xfe[")
    assert run_main(["waypoints", "--points-file", str(f), *FAST, "--out", str(tmp_path / "o")]) == 2
    assert "is not UTF-8 text" in one_line(capsys.readouterr().err)
    f.write_text("[" * 100000 + "]" * 100000)  # nested past Python's recursion limit
    assert run_main(["waypoints", "--points-file", str(f), *FAST, "--out", str(tmp_path / "o")]) == 2
    assert "is not valid JSON" in one_line(capsys.readouterr().err)
    assert left(tmp_path / "o") == []


BAD_OTHER = [
    (ws_main, ["--grid", "2"], "--grid must be in"),
    (ws_main, ["--pretension", "0"], "needs --pretension > 0"),
    (ws_main, ["--mass", "-1"], "mass must be > 0"),
    (ws_main, ["--plane", "sideways"], "invalid choice"),
    (study_main, ["nosuch"], "no built-in study"),
    (study_main, ["--resume", "/nonexistent"], "not a study directory"),
    (study_main, ["robustness", "--samples", "0"], "--samples must be >= 1"),
    (study_main, [], "name a study"),
    (study_main, ["robustness", "--grid", "robot.nope=1,2", "--samples", "1"], "unknown field 'robot.nope'"),
]


@pytest.mark.parametrize("fn, argv, words", BAD_OTHER, ids=[f"{f.__module__} {' '.join(a)}" for f, a, _ in BAD_OTHER])
def test_workspace_and_study_bad_input(tmp_path, capsys, fn, argv, words):
    out = tmp_path / "out"
    assert fn([*argv, "--out", str(out)]) == 2
    assert words in one_line(capsys.readouterr().err)
    assert left(out) == []


def test_unwritable_out_is_refused(tmp_path, capsys):
    target = Path("/proc/cddr-mj-cannot-write-here") if os.geteuid() == 0 else tmp_path / "ro"
    assert run_main(["step", *FAST, "--out", str(target / "runs")]) == 2
    assert "cannot write runs into" in one_line(capsys.readouterr().err)


def test_huge_kp_fails_as_a_run_naming_controller_plant_time(tmp_path, capsys):
    assert run_main(["step", *FAST, "--kp", "1e308", "--controllers", "pi", "--out", str(tmp_path)]) == 1
    line = one_line(capsys.readouterr().err)
    assert "pi on the" in line and "stopped at t=" in line
    (d,) = tmp_path.iterdir()
    assert d.name.endswith(".failed") and (d / "error.txt").read_text()


def test_a_video_larger_than_the_model_buffer(tmp_path, requires_gl):
    assert run_main(["step", "--duration", "0.2", "--fps", "10", "--size", "1920x1080", "--no-figures", "--quiet",
                     "--controllers", "pi", "--out", str(tmp_path)]) == 0
    (d,) = tmp_path.iterdir()
    assert (d / "video.mp4").stat().st_size > 0


def test_a_stale_partial_with_the_same_name_is_skipped(tmp_path, monkeypatch):
    import cddr_mj.pipeline.experiment as experiment

    monkeypatch.setattr(experiment, "utc_stamp", lambda: "20260101T000000Z")
    (tmp_path / ".step-20260101T000000Z.partial").mkdir()
    assert run_main(["step", *FAST, "--out", str(tmp_path)]) == 0
    assert left(tmp_path) == [".step-20260101T000000Z.partial", "step-20260101T000000Z-2"]


def _cli(*argv, **kw):
    return [sys.executable, "-m", "cddr_mj.run", *argv]


def test_two_concurrent_runs_into_one_out(tmp_path):
    procs = [subprocess.Popen(_cli("step", *FAST, "--out", str(tmp_path)), stderr=subprocess.PIPE, text=True) for _ in range(2)]
    for p in procs:
        _, err = p.communicate(timeout=300)
        assert p.returncode == 0, err
    names = left(tmp_path)
    assert len(names) == 2 and all(n.startswith("step-") and "." not in n for n in names)


def test_bogus_mujoco_gl_does_not_break_a_run_without_video(tmp_path):
    env = dict(os.environ, MUJOCO_GL="bogus")
    r = subprocess.run(_cli("step", *FAST, "--out", str(tmp_path)), env=env, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    assert len(left(tmp_path)) == 1


def _entry(which: str, out: Path) -> list[str]:
    """A small, quick command of each entry point, writing into `out`."""
    py = sys.executable
    return {
        "run": _cli("step", "--duration", "1", "--no-video", "--no-figures", "--out", str(out)),
        "workspace": [py, "-m", "cddr_mj.workspace", "--grid", "11", "--out", str(out)],
        "study": [py, "-m", "cddr_mj.study", "robustness", "--samples", "2", "--duration", "1", "--workers", "1",
                  "--quiet", "--out", str(out)],
        "tune": _cli("tune", "step", "--controller", "pi", "--grid", "2", "--max-evals", "1", "--duration", "1",
                     "--workers", "1", "--quiet", "--out", str(out)),
    }[which]


@pytest.mark.parametrize("sink, which", [("closed", "run"), ("full", "run"), ("none", "run"), ("none", "workspace"),
                                         ("none", "study"), ("none", "tune"), ("full", "workspace")])
def test_closed_or_full_stdout(tmp_path, sink, which):
    """stdout a pipe closed by the reader, /dev/full, or no stdout at all (`>&-`): the command
    still succeeds, prints nothing on stderr and leaves one complete directory."""
    argv = _entry(which, tmp_path)
    if sink == "closed":
        p = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        p.stdout.close()
        with p.stderr:
            err = p.stderr.read()
        code = p.wait(timeout=300)
    elif sink == "none":
        r = subprocess.run(argv, stderr=subprocess.PIPE, text=True, timeout=300, preexec_fn=lambda: os.close(1))
        code, err = r.returncode, r.stderr
    else:
        with open("/dev/full", "w") as full:
            r = subprocess.run(argv, stdout=full, stderr=subprocess.PIPE, text=True, timeout=300)
        code, err = r.returncode, r.stderr
    assert code == 0, err
    assert "Traceback" not in err and err.strip() == ""
    assert len(left(tmp_path)) == 1 and not left(tmp_path)[0].startswith(".") and "." not in left(tmp_path)[0][-8:]


def _wait_for(pred, timeout=120):
    t = time.time()
    while time.time() - t < timeout:
        if pred():
            return True
        time.sleep(0.02)
    return False


@pytest.mark.parametrize("sig, phase", [(signal.SIGINT, "simulation"), (signal.SIGTERM, "simulation"),
                                        (signal.SIGTERM, "video"), (signal.SIGINT, "video"), (signal.SIGHUP, "simulation")])
def test_signals_end_in_one_clean_failure(tmp_path, sig, phase, requires_gl):
    psutil = pytest.importorskip("psutil")
    argv = (["square", "--duration", "110", "--no-video", "--no-figures", "--quiet"] if phase == "simulation"
            else ["square", "--duration", "40", "--fps", "30", "--no-figures", "--quiet"])
    p = subprocess.Popen(_cli(*argv, "--out", str(tmp_path)), stderr=subprocess.PIPE, text=True)
    partial = lambda: [d for d in tmp_path.glob(".*.partial")]  # noqa: E731
    if phase == "simulation":
        assert _wait_for(lambda: partial() and psutil.Process(p.pid).children())
        time.sleep(0.5)
    else:
        assert _wait_for(lambda: partial() and (partial()[0] / "metrics.json").exists(), timeout=200)
        time.sleep(1.0)
    children = [c.pid for c in psutil.Process(p.pid).children(recursive=True)]
    p.send_signal(sig)
    _, err = p.communicate(timeout=60)
    code = p.returncode
    want = {signal.SIGINT: 130, signal.SIGTERM: 143, signal.SIGHUP: 129}[sig]
    assert code == want, err
    assert "interrupted" in one_line(err)
    (d,) = tmp_path.iterdir()
    assert d.name.endswith(".failed") and "interrupted" in (d / "error.txt").read_text()
    time.sleep(1.0)
    alive = [c for c in children if psutil.pid_exists(c) and psutil.Process(c).status() != psutil.STATUS_ZOMBIE]
    assert alive == []  # no orphaned workers or figure child


@pytest.mark.parametrize("damage, words", [
    (("metrics.json", b"\xff\xfe"), "UnicodeDecodeError"),
    (("config.json", b"{"), "JSONDecodeError"),
])
def test_report_on_corrupted_files_is_one_line(tmp_path, capsys, damage, words):
    from cddr_mj.cli.report import main as report_main
    from cddr_mj.cli.run import main

    assert main(["step", "--duration", "1", "--no-video", "--no-figures", "--quiet", "--out", str(tmp_path)]) == 0
    (d,) = tmp_path.iterdir()
    (d / "report.md").unlink()
    name, content = damage
    (d / name).write_bytes(content)
    capsys.readouterr()
    assert report_main([str(d)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and words in err[0] and "rerun the run" in err[0]


@pytest.mark.parametrize("damage, words", [
    (("metrics.json", b'{"x": 1}'), "metrics.json has no runs"),
    (("trajectories.npz", b"PK\x03\x04broken"), "is not a complete run directory"),
    (("metrics.json", b"\xff"), "is not a complete run directory"),
    (("trajectories.npz", "flip"), "is not a complete run directory"),  # a whole zip, a member damaged
])
def test_load_run_on_damaged_directories_is_a_config_error(tmp_path, damage, words):
    import cddr_mj
    from cddr_mj.cli.run import main

    assert main(["step", "--duration", "1", "--no-video", "--no-figures", "--quiet", "--out", str(tmp_path)]) == 0
    (d,) = tmp_path.iterdir()
    name, content = damage
    if content == "flip":
        b = bytearray((d / name).read_bytes())
        b[len(b) // 2 : len(b) // 2 + 200] = bytes(x ^ 0xFF for x in b[len(b) // 2 : len(b) // 2 + 200])
        content = bytes(b)
    (d / name).write_bytes(content)
    with pytest.raises(cddr_mj.ConfigError, match=words):
        cddr_mj.load_run(d)


def test_a_negative_seed_is_refused_up_front(tmp_path, capsys):
    from cddr_mj.cli.run import main

    assert main(["step", "--seed", "-1", "--no-video", "--out", str(tmp_path)]) == 2
    assert "--seed must be a whole number >= 0, got -1" in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("body, words, code", [
    ("    def step(self, obs):\n        if obs.k == 3:\n            raise KeyError('gain')\n        return np.zeros(2)\n",
     "boom on the kinematic plant stopped at t=0.30 s: Boom.step raised KeyError: 'gain'", 1),
    ("    def step(self, obs):\n        raise SystemExit(0)\n", "boom on the kinematic plant stopped at t=0.00 s: Boom.step exited (0)", 1),
    ("    def reset(self, obs):\n        raise TypeError('bad start')\n    def step(self, obs):\n        return np.zeros(2)\n",
     "Boom.reset raised TypeError: bad start", 1),
])
def test_a_users_controller_failing_is_named_by_class_and_method(tmp_path, capsys, clean_registry, body, words, code):
    from cddr_mj.cli.run import main

    f = tmp_path / "boom.py"
    f.write_text("import numpy as np\nfrom cddr_mj import Controller\n\n\nclass Boom(Controller):\n    name = 'boom'\n" + body)
    assert main(["step", "--controllers", f"{f}:Boom", "--plant", "kinematic", "--duration", "1", "--no-video",
                 "--no-figures", "--workers", "1", "--out", str(tmp_path / "o")]) == code
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and words in err[0] and "internal error" not in err[0]
    (failed,) = (tmp_path / "o").iterdir()
    assert failed.name.endswith(".failed") and words in (failed / "error.txt").read_text().splitlines()[0]


def test_a_module_that_exits_while_loading_is_one_line(tmp_path, capsys, clean_registry):
    from cddr_mj.cli.run import main

    f = tmp_path / "exits.py"
    f.write_text("import sys\nsys.exit(0)\n")
    assert main(["step", "--controllers", f"{f}:X", "--no-video", "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "loading it exited (0); a module must not call sys.exit at import" in err[0]
    assert not (tmp_path / "o").exists() or list((tmp_path / "o").iterdir()) == []


def test_exit_now_ends_a_process_whose_shutdown_would_hang(tmp_path):
    """A process whose interpreter shutdown would wait for ever on a non-daemon thread (as a
    pool's management thread blocked on a killed worker's pipe did) ends with its code at
    once, its output flushed."""
    code = ("import threading, time\n"
            "from cddr_mj.core.signals import exit_now\n"
            "threading.Thread(target=lambda: time.sleep(600)).start()  # non-daemon: shutdown would join it\n"
            "print('reported')\n"
            "exit_now(143)\n")
    t0 = time.monotonic()
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert r.returncode == 143 and r.stdout.strip() == "reported"
    assert time.monotonic() - t0 < 30


def test_a_signal_whose_raise_a_finalizer_drops_still_fails_the_run(tmp_path):
    """CPython runs a signal's handler wherever the main thread next runs Python code; in a
    `__del__` the Interrupted it raises is dropped ("Exception ignored"), and later signals
    are ignored. The run directory must still end failed, not complete, with no noise."""
    code = ("import os, signal, sys\n"
            "from pathlib import Path\n"
            "from cddr_mj.core import signals\n"
            "from cddr_mj.core.rundir import run_directory\n"
            "signals.install()\n"
            "class Lost:\n"
            "    def __del__(self):\n"
            "        os.kill(os.getpid(), signal.SIGHUP)\n"
            "        sum(range(1000))\n"
            "try:\n"
            "    with run_directory(Path(sys.argv[1]), 'r') as rd:\n"
            "        Lost()\n"
            "        rd.write_text('x.txt', 'x')\n"
            "except signals.Interrupted as exc:\n"
            "    print('interrupted', exc.code)\n")
    r = subprocess.run([sys.executable, "-c", code, str(tmp_path)], capture_output=True, text=True, timeout=60)
    assert r.stdout.strip() == "interrupted 129", (r.stdout, r.stderr)
    assert r.stderr == ""  # the dropped raise is not printed: the command's one line says it
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r.failed"]
    assert "SIGHUP" in (tmp_path / "r.failed" / "error.txt").read_text()


@pytest.fixture
def silent_scheduler():
    """A TCP server that accepts connections and never answers (a scheduler that hangs)."""
    import socket
    import threading

    srv = socket.socket()
    srv.bind(("127.0.0.1", 0))
    srv.listen(8)
    held = []
    stop = threading.Event()

    def serve():
        srv.settimeout(0.2)
        while not stop.is_set():
            try:
                held.append(srv.accept()[0])
            except OSError:
                pass

    th = threading.Thread(target=serve, daemon=True)
    th.start()
    yield f"tcp://127.0.0.1:{srv.getsockname()[1]}"
    stop.set()
    th.join()
    for c in held:
        c.close()
    srv.close()


@pytest.mark.parametrize("entry", ["study", "tune"])
def test_a_scheduler_that_never_answers_is_bounded_by_timeout(tmp_path, capsys, silent_scheduler, entry):
    """--timeout bounds the handshake too: one line, exit 2, nothing written, in about --timeout."""
    out = tmp_path / "out"
    argv = ["--samples", "2", "--scheduler", silent_scheduler, "--timeout", "1", "--out", str(out)]
    t = time.monotonic()
    if entry == "study":
        code = study_main(["robustness", *argv])
    else:
        code = run_main(["tune", "step", "--controller", "pi", "--robust", "robustness", *argv])
    took = time.monotonic() - t
    err = capsys.readouterr().err
    assert code == 2 and f"cannot reach the Dask scheduler at {silent_scheduler} within 1 s" in one_line(err)
    assert took < 8.0 and left(out) == []


@pytest.mark.parametrize("module", ["run", "study", "report", "workspace", "view", "bench", "tune"])
def test_each_documented_module_runs_once_under_python_m(module):
    """`python -m cddr_mj.X --help` prints nothing on stderr: no module the package imports is
    run as __main__ (runpy's "found in sys.modules" warning, the module executed twice)."""
    r = subprocess.run([sys.executable, "-m", f"cddr_mj.{module}", "--help"], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0 and r.stderr == "", r.stderr
    assert "usage" in r.stdout.lower() or "python -m cddr_mj" in r.stdout


def test_workspace_at_on_the_paper_robot_and_an_interrupt_are_one_line(tmp_path, capsys, monkeypatch):
    out = tmp_path / "out"
    assert ws_main(["--at", "z=1", "--out", str(out)]) == 2
    assert "slices x-y at its other coordinates (none)" in one_line(capsys.readouterr().err) and left(out) == []
    import cddr_mj.cli.workspace as ws

    def interrupted(*a, **k):
        raise KeyboardInterrupt

    monkeypatch.setattr(ws, "robot_map", interrupted)
    assert ws_main(["--grid", "11", "--out", str(out)]) == 130
    assert "interrupted" in one_line(capsys.readouterr().err)
    assert not [n for n in left(out) if not n.endswith(".failed")]


def _marked(marker: str, psutil) -> list:
    """Every live process (zombies aside) whose environment carries `marker`: a run's own
    processes, its pool workers and their replacements, wherever they were reparented."""
    out = []
    for proc in psutil.process_iter():
        try:
            if proc.environ().get("CDDR_SIGNAL_TEST") == marker and proc.status() != psutil.STATUS_ZOMBIE:
                out.append(proc)
        except (psutil.NoSuchProcess, psutil.AccessDenied, psutil.ZombieProcess):
            pass
    return out


@pytest.mark.slow
def test_twenty_runs_signalled_at_random_moments_exit_cleanly_and_leave_nothing(tmp_path, requires_gl):
    """20 runs (simulation and video phases), each sent SIGINT, SIGTERM, SIGHUP or a burst of
    three SIGINTs at a random moment once its run directory exists: each exits within 10 s
    with the signal's code and one line (or 0, complete, if it finished first), leaves no
    `.partial`, and no process of its own (found by its environment, so neither a replacement
    worker nor an orphan reparented to init escapes) is alive 2 s later."""
    import random

    psutil = pytest.importorskip("psutil")
    rng = random.Random(20)
    sigs = [("int", signal.SIGINT), ("term", signal.SIGTERM), ("hup", signal.SIGHUP), ("burst", signal.SIGINT)]
    codes = {signal.SIGINT: 130, signal.SIGTERM: 143, signal.SIGHUP: 129}
    cases = [(i, *sigs[i % 4], rng.uniform(0.0, 2.5), i % 3 == 2) for i in range(20)]
    started = []
    try:
        _signal_twenty(tmp_path, cases, codes, started, psutil)
    finally:  # a failed case leaves no process or pipe behind for the next tests to trip on
        for p in started:
            if p.poll() is None:
                p.kill()
            p.communicate()


def _signal_twenty(tmp_path, cases, codes, started, psutil):
    import uuid

    for pair in range(0, 20, 2):  # two at a time: the machine has two cores
        procs = []
        for i, kind, sig, delay, video in cases[pair:pair + 2]:
            out = tmp_path / f"run{i}"
            out.mkdir()
            argv = (["square", "--duration", "20", "--fps", "10", "--size", "320x240", "--no-figures", "--quiet"] if video
                    else ["square", "--duration", "110", "--no-video", "--no-figures", "--quiet"])
            marker = uuid.uuid4().hex
            env = dict(os.environ, CDDR_SIGNAL_TEST=marker)
            p = subprocess.Popen(_cli(*argv, "--out", str(out)), stderr=subprocess.PIPE, text=True, env=env)
            started.append(p)
            procs.append((i, kind, sig, delay, out, marker, p))
        for i, kind, sig, delay, out, marker, p in procs:
            assert _wait_for(lambda: any(out.glob(".*.partial")) or p.poll() is not None), f"run {i} never started"
            time.sleep(delay)
            for _ in range(3 if kind == "burst" else 1):
                if p.poll() is None:
                    p.send_signal(sig)
        for i, kind, sig, delay, out, marker, p in procs:
            t = time.monotonic()
            _, err = p.communicate(timeout=60)
            assert time.monotonic() - t < 10.0, f"run {i} ({kind}) took more than 10 s to exit"
            names = left(out)
            assert not [n for n in names if n.endswith(".partial")], (i, kind, names)
            if p.returncode == 0:  # it finished before the signal
                assert len(names) == 1 and "." not in names[0][-8:], (i, names)
            else:
                assert p.returncode == codes[sig], (i, kind, p.returncode, err)
                assert "interrupted" in one_line(err), (i, kind, err)
                assert len(names) == 1 and names[0].endswith(".failed"), (i, names)
        time.sleep(2.0)
        for i, kind, sig, delay, out, marker, p in procs:
            alive = _marked(marker, psutil)
            for proc in alive:
                proc.kill()
            assert alive == [], f"run {i} ({kind}) left {[pr.pid for pr in alive]} alive"


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_a_study_interrupted_mid_run_is_one_line_and_leaves_no_worker(tmp_path, sig):
    """A signal while Dask workers run: exit 130/143, one line naming --resume, the finished
    parts kept, and no process of the study (workers, nannies) alive 2 s later."""
    import uuid

    psutil = pytest.importorskip("psutil")
    marker = uuid.uuid4().hex
    env = dict(os.environ, CDDR_SIGNAL_TEST=marker)
    p = subprocess.Popen([sys.executable, "-m", "cddr_mj.study", "robustness", "--samples", "8", "--duration", "20",
                          "--workers", "2", "--batch", "1", "--quiet", "--out", str(tmp_path)],
                         stderr=subprocess.PIPE, text=True, env=env)
    assert _wait_for(lambda: list(tmp_path.glob("*/rows/part-*.parquet")) or p.poll() is not None, timeout=200)
    p.send_signal(sig)
    _, err = p.communicate(timeout=60)
    assert p.returncode == {signal.SIGINT: 130, signal.SIGTERM: 143}[sig], err
    assert "resume with --resume" in one_line(err)
    time.sleep(2.0)
    alive = _marked(marker, psutil)
    for proc in alive:
        proc.kill()
    assert alive == []


def test_a_controller_printing_to_a_closed_stdout_does_not_fail_its_run(tmp_path):
    """A user's controller prints every sample while the reader of stdout has gone: the run
    completes (stdout then points at /dev/null), with nothing on stderr."""
    f = tmp_path / "chatty.py"
    f.write_text("from cddr_mj import Controller\n\nclass Chatty(Controller):\n    name = 'chatty'\n\n"
                 "    def step(self, obs):\n        print('step', obs.k, obs.error)\n        return 2.0 * obs.error\n")
    out = tmp_path / "o"
    p = subprocess.Popen(_cli("step", "--controllers", f"{f}:Chatty", "--duration", "2", "--no-video", "--no-figures",
                              "--out", str(out)), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    p.stdout.close()
    with p.stderr:
        err = p.stderr.read()
    assert p.wait(timeout=300) == 0, err
    assert err.strip() == "" and len(left(out)) == 1 and "." not in left(out)[0][-8:]


@pytest.mark.parametrize("name, content, words", [
    ("bin.csv", b"\xff\xfe\x00bin", "is not UTF-8 text"),
    ("deep.json", b"[" * 100000 + b"]" * 100000, "is not valid JSON"),
    ("huge.csv", b"t,x,y\n0," + b"1" * 1_000_000 + b",0\n", "must hold rows of t, x, y numbers"),
    ("bad.json", b'[{"t": 0}]', "must hold rows of t, x, y numbers"),
])
def test_hostile_reference_files_are_bad_input(tmp_path, capsys, name, content, words):
    """A binary, a too-deep, a one-megabyte-field or a field-less timed reference file: exit 2,
    one line naming the file, nothing written (they were internal errors with a .failed run)."""
    f = tmp_path / name
    f.write_bytes(content)
    out = tmp_path / "o"
    assert run_main(["timed", "--reference-file", str(f), *FAST, "--out", str(out)]) == 2
    line = one_line(capsys.readouterr().err)
    assert f"--reference-file {f}" in line and words in line and left(out) == []


@pytest.mark.parametrize("argv", [["step", "--anchor-offsets"], ["step", "--target"], ["waypoints", "--points"],
                                  ["step", "--set", "smc.lam="]])
def test_a_huge_deeply_nested_flag_value_is_one_short_line(tmp_path, capsys, argv):
    """50 000 nested brackets as a flag's value: exit 2, one line, the echo cut (it was a
    RecursionError traceback for --anchor-offsets, a 100 kB line for the others)."""
    deep = "[" * 50000 + "]" * 50000
    argv = [*argv[:-1], argv[-1] + deep] if argv[-1].endswith("=") else [*argv, deep]
    out = tmp_path / "o"
    assert run_main([*argv, *FAST, "--out", str(out)]) == 2
    line = one_line(capsys.readouterr().err)
    assert len(line) <= 1080 and left(out) == []


def test_a_signal_wrapped_by_python_ends_as_the_signal_not_as_a_bug(tmp_path, monkeypatch, capsys):
    """Python 3.11 wraps an exception raised while a class is created (a signal landing in
    matplotlib's import did) in a RuntimeError: the run still ends as interrupted, 143."""
    import signal

    from cddr_mj.cli import run as run_cli
    from cddr_mj.core.signals import Interrupted, interrupt_in

    inner = Interrupted(signal.SIGTERM)
    try:
        try:
            raise inner
        except Interrupted as e:
            raise RuntimeError("Error calling __set_name__") from e
    except RuntimeError as wrapped:
        assert interrupt_in(wrapped) is inner
    assert interrupt_in(RuntimeError("a bug")) is None and interrupt_in(ValueError()) is None

    def boom(*a, **k):
        try:
            raise Interrupted(signal.SIGTERM)
        except Interrupted as e:
            raise RuntimeError("Error calling __set_name__ on '_axis_method_wrapper'") from e

    monkeypatch.setattr(run_cli, "execute", boom)
    assert run_cli.main(["step", "--duration", "1", "--no-video", "--out", str(tmp_path)]) == 143
    err = capsys.readouterr().err
    assert "interrupted by SIGTERM" in err and "internal error" not in err


def test_a_signal_that_ctypes_turned_into_an_argument_error_ends_as_the_signal(tmp_path):
    """ctypes turns an exception raised while it converts an argument into
    `ArgumentError("argument 1: Interrupted: ...")` with no chain (seen in CI: a SIGHUP'd run
    that ended as "internal error", exit 1). Once a signal has arrived, the command ends as
    interrupted, with the signal's code, whatever the exception says."""
    code = ("import ctypes, os, signal, sys\n"
            "from cddr_mj.cli import run\n"
            "class Arg:\n"
            "    @classmethod\n"
            "    def from_param(cls, v):\n"
            "        os.kill(os.getpid(), signal.SIGHUP)\n"
            "        sum(range(1000))\n"
            "        return 0\n"
            "def execute(*a, **k):\n"
            "    f = ctypes.CDLL(None).getpid\n"
            "    f.argtypes = [Arg]\n"
            "    f(1)\n"
            "run.execute = execute\n"
            "sys.argv = ['run', 'step', '--duration', '1', '--no-video', '--out', sys.argv[1]]\n"
            "run.main()\n")
    r = subprocess.run([sys.executable, "-c", code, str(tmp_path)], capture_output=True, text=True, timeout=120)
    assert r.returncode == 129, (r.returncode, r.stderr)
    assert "interrupted by SIGHUP" in r.stderr and "internal error" not in r.stderr, r.stderr
    assert len(r.stderr.strip().splitlines()) == 1, r.stderr


def test_a_warning_raised_while_a_signal_unwinds_the_run_is_not_printed(monkeypatch):
    """Once a signal has arrived, a library's warning is its consequence (matplotlib warned
    "Unable to import Axes3D" when a SIGHUP landed in its import, a second and third line
    beside the run's "interrupted"): it is not shown."""
    import warnings

    from cddr_mj.core import signals

    monkeypatch.setattr(signals, "_first", None)
    with warnings.catch_warnings(record=True) as shown:
        warnings.simplefilter("always")
        warnings.warn("before the signal")
        with pytest.raises(signals.Interrupted):
            signals._raise(signal.SIGHUP, None)
        warnings.warn("Unable to import Axes3D")
    assert [str(w.message) for w in shown] == ["before the signal"]
