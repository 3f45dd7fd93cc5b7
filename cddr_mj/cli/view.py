"""MuJoCo's interactive viewer on a run:

    python -m cddr_mj.view SCENARIO [the options of python -m cddr_mj.run]   a controller, simulated, shown live
    python -m cddr_mj.view --replay RUN_DIR [--plant P] [--controller C]      a run directory

The first chosen controller runs on the physics plant (or the first chosen plant); it is
simulated (a 110 s run takes about a second), then played at `--speed` times real time in
`mujoco_viewer.launch_passive`, with each cable coloured by its tension. Without a display
the viewer cannot open: one line says so (exit 1); `python -m cddr_mj.run` writes a video."""

from __future__ import annotations

import argparse
import os
import sys
import time

import numpy as np
from cddr_mj.core.errors import ConfigError
from cddr_mj.model.mjcf import build_model, pose_to_qpos
from cddr_mj.core.registry import has_forces
from cddr_mj.cli.run import config_from_args, parse
from cddr_mj.sim.simulation import SimulationError, simulate
from cddr_mj.pipeline import api
from cddr_mj.core import flags
from cddr_mj.core.lazy import mujoco
from cddr_mj.core.lazy import mujoco_viewer
PROG = "python -m cddr_mj.view"


def has_display() -> str | None:
    """None where a window can open, else why not."""
    if sys.platform.startswith("linux") and not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        return "no display (DISPLAY and WAYLAND_DISPLAY are unset)"
    return None


def frames(record, fps: float = 60.0, speed: float = 1.0) -> np.ndarray:
    """Dense-grid indices to show at `fps` frames per second of wall time."""
    dt = float(record.t_dense[1] - record.t_dense[0]) if len(record.t_dense) > 1 else 1.0
    step = max(1, int(round(speed / fps / dt)))
    return np.arange(0, len(record.t_dense), step)


def play(cfg, record, viewer, m, d, speed: float = 1.0, fps: float = 60.0, clock=time) -> int:
    """Show `record` through the model `m` and data `d` that `viewer` displays (its sync()
    and is_running(), as launch_passive's handle has); returns the frames shown."""

    geo = cfg.robot.plant_geometry
    qpos = pose_to_qpos(geo, record.position_dense)
    ten = record.tension_dense
    hi = max(cfg.physics.t_high, 1e-9)
    shown = 0
    t0 = clock.perf_counter()
    for j in frames(record, fps, speed):
        if not viewer.is_running():
            break
        d.qpos[: qpos.shape[1]] = qpos[j]
        mujoco.mj_fwdPosition(m, d)
        if ten is not None:
            f = np.clip(ten[j] / hi, 0.0, 1.0)
            m.tendon_rgba[:, :3] = np.stack([0.9 - 0.6 * f, 0.55 - 0.4 * f, 0.1 + 0 * f], axis=1)
            m.tendon_rgba[:, 3] = np.where(ten[j] < 1e-3, 0.25, 1.0)
        viewer.sync()
        shown += 1
        wait = t0 + record.t_dense[j] / speed - clock.perf_counter()
        if wait > 0:
            clock.sleep(wait)
    return shown


def _shown_plant(names: list[str]) -> str:
    """The first plant with forces (the physics plant), else the first."""

    return next((p for p in names if has_forces(p)), names[0])


def _record(a, argv_run):
    """(cfg, record) to show: a run directory's, or a fresh simulation of the run options."""

    if a.replay:
        res = api.load_run(a.replay)
        plant = a.plant or _shown_plant(list(res.records))
        if plant not in res.records:
            raise ConfigError(f"--plant {plant}: the run has {', '.join(res.records)}")
        controller = a.controller or next(iter(res.records[plant]))
        if controller not in res.records[plant]:
            raise ConfigError(f"--controller {controller}: the run has {', '.join(res.records[plant])}")
        return res.config, res.records[plant][controller]

    ra = parse(argv_run)
    cfg = config_from_args(ra)
    return cfg, simulate(cfg, cfg.controller_names[0], _shown_plant(list(cfg.plant_names)))


def main(argv: list[str] | None = None) -> int:

    argv = list(sys.argv[1:] if argv is None else argv)
    p = flags.Parser(prog=PROG, description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter,
                   epilog="exit codes: 0 done, 1 no display or a run that stopped, 2 bad input", add_help=False)
    p.add_argument("--replay", default=None, metavar="RUN_DIR")
    p.add_argument("--plant", default=None)
    p.add_argument("--controller", default=None)
    p.add_argument("--speed", type=flags.finite_float("--speed"), default=1.0)
    p.add_argument("-h", "--help", action="store_true")
    try:
        a, rest = p.parse_known_args(argv)
    except SystemExit as exc:
        return int(exc.code or 0)
    except ConfigError as exc:  # a bad --speed: one line, exit 2
        flags.print_error(PROG, "error", str(exc))
        return 2
    if a.help or not (a.replay or rest):
        p.print_help()
        return 0
    try:
        if a.speed <= 0:
            raise ConfigError("--speed must be > 0")
        if a.replay and rest:
            raise ConfigError(f"--replay shows a run directory; {rest[0]} is a run option")
        cfg, record = _record(a, rest)
    except SystemExit as exc:
        return int(exc.code or 0)
    except ConfigError as exc:
        flags.print_error(PROG, "error", str(exc))
        return 2
    except SimulationError as exc:
        flags.print_error(PROG, "error", str(exc))
        return 1
    why = has_display()
    if why:
        flags.print_error(PROG, "error", f"{why}: the interactive viewer needs a desktop; "
                        "python -m cddr_mj.run writes the same run as a video")
        return 1

    model = build_model(cfg.robot)
    data = mujoco.MjData(model)
    with mujoco_viewer.launch_passive(model, data) as viewer:
        play(cfg, record, viewer, model, data, a.speed)
    return 0
