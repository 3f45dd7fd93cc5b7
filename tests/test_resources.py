"""core.resources.check, by its numbers: the substeps that resolve the servos (and no fewer),
the physics steps a run may take, the memory of its records and the disk of its files, each
refusal word for word (from its estimate's own formula: steps × runs × 440 B of records;
steps / dense_every × runs × 200 B plus frames × width × height × 0.02 B of files)."""

import types

import pytest

import cddr_mj
from cddr_mj.core import resources
from cddr_mj.core.errors import ConfigError


def test_substeps_that_resolve_the_servos_are_accepted_and_one_fewer_is_not():
    cfg = cddr_mj.config("step", duration=1.0)
    assert cfg.physics.resolving_substeps == 2
    resources.check(cddr_mj.config("step", substeps=2, duration=1.0))
    with pytest.raises(ConfigError) as exc:
        resources.check(cddr_mj.config("step", substeps=1, duration=1.0))
    assert str(exc.value) == ("--substeps 1 steps the physics at 0.001 s, which does not resolve the servos' time "
                              "constant m/kv = 0.001 s with RK4: use --substeps 2 or more, or leave it out")


def test_too_many_physics_steps_say_why_and_what_to_change(monkeypatch):
    with pytest.raises(ConfigError) as exc:  # one physics step per record step: nothing to say about the servos
        resources.check(cddr_mj.config("step", kv=50.0, duration=3e5))
    assert str(exc.value) == ("--duration 300000 s is 3e+08 physics steps per run, more than the 2e+08 this tool "
                              "accepts; shorten the run")
    with pytest.raises(ConfigError) as exc:
        resources.check(cddr_mj.config("step", kv=1e5, duration=110.0))
    assert str(exc.value) == ("--duration 110 s is 2.2e+08 physics steps per run (the physics step is --timestep / "
                              "2000 = 5e-07 s, to resolve the servos' time constant m/kv = 1e-06 s with RK4), more than "
                              "the 2e+08 this tool accepts; shorten the run or lower --kv / raise --mass")
    monkeypatch.setattr(resources, "available_memory", lambda: 1 << 62)
    resources.check(cddr_mj.config("step", kv=50.0, duration=2e5))  # 2e8 physics steps: the limit itself
    with pytest.raises(ConfigError) as exc:  # two substeps (the default): the servos are why
        resources.check(cddr_mj.config("step", duration=2e5))
    assert str(exc.value) == ("--duration 200000 s is 4e+08 physics steps per run (the physics step is --timestep / 2 "
                              "= 0.0005 s, to resolve the servos' time constant m/kv = 0.001 s with RK4), more than the "
                              "2e+08 this tool accepts; shorten the run or lower --kv / raise --mass")


def test_the_memory_estimate_is_steps_times_runs_times_440_bytes(monkeypatch):
    cfg = cddr_mj.config("step", duration=1.0)  # 1000 steps, 3 controllers x 2 plants
    need = 1000 * 6 * 440
    monkeypatch.setattr(resources, "available_memory", lambda: need / 0.7 * 1.01)
    resources.check(cfg)
    monkeypatch.setattr(resources, "available_memory", lambda: need / 0.7 * 0.99)
    with pytest.raises(ConfigError) as exc:
        resources.check(cfg)
    assert str(exc.value) == ("6 runs of 1e+03 steps need about 0.00246 GiB of memory; this machine has 0.00348 GiB "
                              "available; shorten --duration, raise --timestep or choose fewer controllers/plants")
    one = cddr_mj.config("step", duration=1.0, controllers=("pi",), plants=("kinematic",))
    resources.check(one)  # one run needs a sixth of it


def test_the_disk_estimate_counts_the_records_and_the_frames(monkeypatch, tmp_path):
    cfg = cddr_mj.config("step", duration=1.0)  # 30 frames of 640 x 480
    # trajectories.npz, and every step's records in the file they are shared through while the outputs are drawn
    rec = 1000 / cfg.output.dense_every * 6 * 200 + 1000 * 6 * 200
    frames = 1.0 * cfg.output.video.fps / cfg.output.video.speed
    disk = rec + frames * 640 * 480 * 0.02
    assert frames == 30.0 and (cfg.output.video.width, cfg.output.video.height) == (640, 480)
    for free, ok in ((disk * 1.01, True), (disk * 0.99, False)):
        monkeypatch.setattr(resources.shutil, "disk_usage", lambda p, free=free: types.SimpleNamespace(free=free))
        if ok:
            resources.check(cfg, tmp_path)
        else:
            with pytest.raises(ConfigError) as exc:
                resources.check(cfg, tmp_path)
            assert str(exc.value) == (f"the run's files need about {resources.gib(disk)} and {tmp_path} has "
                                      f"{resources.gib(free)} free; free space, raise --dense-every or pass --no-video")
            # 10-step dense records (120 kB), the shared records (1.2 MB) and the frames (184 kB)
            assert resources.gib(disk) == "0.0014 GiB"
    no_video = cddr_mj.config("step", duration=1.0, video=False)
    monkeypatch.setattr(resources.shutil, "disk_usage", lambda p: types.SimpleNamespace(free=rec * 1.01))
    resources.check(no_video, tmp_path)  # without a video only the records count
    with pytest.raises(ConfigError, match="raise --dense-every or pass --no-video"):
        resources.check(cfg, tmp_path)
    fast = cddr_mj.config("step", duration=1.0, speed=2.0)  # twice the speed: half the frames
    monkeypatch.setattr(resources.shutil, "disk_usage",
                        lambda p: types.SimpleNamespace(free=(rec + 15 * 640 * 480 * 0.02) * 1.01))
    resources.check(fast, tmp_path)
    with pytest.raises(ConfigError):
        resources.check(cfg, tmp_path)
    twice = cddr_mj.config("step", duration=1.0, video=False, dense_every=20)  # half the file's records of 10
    monkeypatch.setattr(resources.shutil, "disk_usage",
                        lambda p: types.SimpleNamespace(free=(60_000 + 1_200_000) * 1.01))
    resources.check(twice, tmp_path)
