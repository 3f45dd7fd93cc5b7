"""python -m cddr_mj.view: one line without a display; the playback drives a viewer
(here a stand-in with sync/is_running) through every shown frame at the run's pace."""

import mujoco
import numpy as np

import cddr_mj
from cddr_mj.cli import view
from cddr_mj.model.mjcf import build_model
from cddr_mj.sim.simulation import simulate


class FakeViewer:
    def __init__(self, data, stop_after=None):
        self.data, self.synced, self.stop_after = data, [], stop_after

    def is_running(self):
        return self.stop_after is None or len(self.synced) < self.stop_after

    def sync(self):
        self.synced.append(self.data.qpos.copy())


class FakeClock:
    def __init__(self):
        self.t, self.slept = 0.0, 0.0

    def perf_counter(self):
        return self.t

    def sleep(self, s):
        self.t += s
        self.slept += s


def test_without_a_display_view_says_so_in_one_line(monkeypatch, capsys):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    assert view.main(["step", "--duration", "0.5", "--controllers", "pi", "--plant", "physics"]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "no display" in err[0] and "python -m cddr_mj.run writes the same run as a video" in err[0]


def test_bad_view_options_are_one_line(capsys, tmp_path):
    assert view.main(["--replay", str(tmp_path / "nothing")]) == 2
    assert "not a complete run directory" in capsys.readouterr().err
    assert view.main(["step", "--kp", "x"]) == 2


def test_playback_shows_the_run_at_its_pace():
    for robot in ("cddr4", "ipanema1"):
        cfg = cddr_mj.config("step", robot=robot, duration=1.0, controllers=("smc",), plants=("physics",))
        rec = simulate(cfg, "smc", "physics")
        m = build_model(cfg.robot)
        d = mujoco.MjData(m)
        v, clock = FakeViewer(d), FakeClock()
        n = view.play(cfg, rec, v, m, d, speed=2.0, fps=50.0, clock=clock)
        idx = view.frames(rec, 50.0, 2.0)
        assert n == len(idx) == len(v.synced) and np.all(np.diff(idx) == 40)  # 2x real time at 50 fps: every 40 ms
        assert abs(clock.slept - rec.t_dense[idx[-1]] / 2.0) < 1e-9  # paced to the last shown time
        want = rec.position_dense[idx[-1]]
        got = v.synced[-1][:3] if robot == "ipanema1" else v.synced[-1]
        np.testing.assert_allclose(got, want[:3] if robot == "ipanema1" else want, atol=1e-12)
        stopped = FakeViewer(d, stop_after=3)
        assert view.play(cfg, rec, stopped, m, d, clock=FakeClock()) == 3  # the window was closed
