"""Up-front estimates of what a run needs — memory for its records, disk for its files, the
tools it calls — refused with the numbers before anything is simulated or written."""

from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path

from cddr_mj.core.errors import ConfigError
import imageio_ffmpeg

BYTES_PER_STEP = 440  # measured order: dense records of one run (~24 floats per step) and their copies
MAX_STEPS = 2e8  # per run: 55 h at 1 ms; beyond this a run is surely a typo
MIN_PHYSICS_STEP = 1e-6  # s: a stiffer plant (EA of 1e12 N: 2e-8 s, 7 minutes a second) is surely a typo


def available_memory() -> int:
    try:
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        pass
    return 1 << 62


def gib(n: float) -> str:
    return f"{n / 2**30:.3g} GiB"


def check(cfg, out: Path | None = None) -> None:
    steps = cfg.scenario.duration / cfg.robot.timestep
    r = cfg.physics
    if 0 < r.substeps < r.resolving_substeps:
        raise ConfigError(f"--substeps {r.substeps} steps the physics at {r.physics_step:.3g} s, which does not resolve "
                          f"the servos' time constant m/kv = {r.servo_time_constant:.3g} s with {r.integrator}: use "
                          f"--substeps {r.resolving_substeps} or more, or leave it out")
    physics = steps * r.physics_substeps
    if not physics <= MAX_STEPS:
        how = (f" (the physics step is --timestep / {r.physics_substeps} = {r.physics_step:.3g} s, to resolve the "
               + (f"cables' segments, 1/{r.segment_frequency:.3g} rad/s" if getattr(r, "sag", False) else
                  f"servos' time constant m/kv = {r.servo_time_constant:.3g} s") + f" with {r.integrator})"
               if r.physics_substeps > 1 else "")
        raise ConfigError(f"--duration {cfg.scenario.duration:g} s is {physics:.3g} physics steps per run{how}, more "
                          f"than the {MAX_STEPS:.0e} this tool accepts; shorten the run"
                          + (" or lower --kv / raise --mass" if r.physics_substeps > 1 else ""))
    if r.physics_step < MIN_PHYSICS_STEP:
        raise ConfigError(f"the physics step that resolves this plant is {r.physics_step:.3g} s ({r.physics_substeps} "
                          f"steps per --timestep, {physics:.3g} physics steps per run), below the {MIN_PHYSICS_STEP:g} s "
                          "this tool accepts: " + (
                              f"cables of mass step at 1/(ω_max + 4c/m) = 1/{r.segment_frequency:.3g} rad/s; lower "
                              "--cable-ea or --cable-segments, or raise --cable-density" if getattr(r, "sag", False)
                              else "lower --cable-stiffness / --winch-kp or --kv, or raise --mass"))
    runs = len(cfg.controller_names) * len(cfg.plant_names)
    need = steps * runs * BYTES_PER_STEP
    have = available_memory()
    if need > 0.7 * have:
        raise ConfigError(f"{runs} runs of {steps:.3g} steps need about {gib(need)} of memory; this machine has "
                          f"{gib(have)} available; shorten --duration, raise --timestep or choose fewer controllers/plants")
    if out is not None:
        v = cfg.output.video
        frames = cfg.scenario.duration * v.fps / v.speed if v.enabled else 0
        # trajectories.npz, the records mapped from a file while the figures and video are
        # drawn (core.spill: every step, whatever --dense-every), and the video
        disk = (steps / cfg.output.dense_every + steps) * runs * 200 + frames * v.width * v.height * 0.02
        try:
            free = shutil.disk_usage(next(p for p in (Path(out), *Path(out).resolve().parents) if p.exists())).free
        except (OSError, StopIteration):
            free = 1 << 62
        if disk > free:
            raise ConfigError(f"the run's files need about {gib(disk)} and {out} has {gib(free)} free; free space, "
                              "raise --dense-every or pass --no-video")


def check_ffmpeg() -> str:
    """The ffmpeg the video will use, checked to run; else a one-line refusal."""
    try:
        exe = find_ffmpeg()
        r = subprocess.run([exe, "-version"], capture_output=True, timeout=30)
        if r.returncode != 0:
            raise OSError(f"exit code {r.returncode}")
    except Exception as exc:  # missing, broken, not executable
        raise ConfigError(f"ffmpeg does not run ({type(exc).__name__}: {exc}); install Debian's ffmpeg or pass --no-video") from None
    return exe


def drop_unused_gl() -> None:
    """A run that renders nothing must not fail on a bad MUJOCO_GL: forget it before MuJoCo loads."""
    if os.environ.get("MUJOCO_GL") not in (None, "egl", "osmesa", "glfw"):
        os.environ.pop("MUJOCO_GL", None)


def find_ffmpeg() -> str:
    """The system ffmpeg if there is one, else imageio-ffmpeg's bundled binary."""
    exe = shutil.which("ffmpeg")
    if exe:
        return exe

    return imageio_ffmpeg.get_ffmpeg_exe()
