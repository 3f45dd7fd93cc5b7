"""The wrench-feasible workspace map of a robot, as a run directory (workspace.png):
where the tension distribution can hold the effector (its weight in the vertical plane,
nothing in the horizontal one) with every cable in [t_min, t_max], and by how much (the
tension margin). The maps themselves are `cddr_mj.model.feasibility`'s.

    python -m cddr_mj.workspace [--plane vertical] [--mass 0.1] [--pretension 0.5] [--t-max 50]
                                [--tension-method closed_form] [--grid 121] [--out runs]
    python -m cddr_mj.workspace --robot NAME|FILE.toml [--at z=...,rz=...] [--grid 61]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from cddr_mj.core import flags
from cddr_mj.model.config import PhysicsParams, RobotConfig
from cddr_mj.core.errors import ConfigError
from cddr_mj.model.feasibility import robot_map, write
from cddr_mj.core.rundir import check_writable, run_directory, utc_stamp
from cddr_mj.core.signals import Interrupted, install, surfaced


def main(argv: list[str] | None = None) -> int:

    prog = "python -m cddr_mj.workspace"
    if argv is None:
        install()
        flags.tolerant_stdout()
    argv = list(sys.argv[1:] if argv is None else argv)
    p = flags.Parser(prog=prog, description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter,
                   epilog="exit codes: 0 done, 2 bad input")
    flags.add_flags(p, [RobotConfig, PhysicsParams], set())
    p.add_argument("--grid", type=flags.integer, default=None, help="grid points per axis (default: 121 for a robot of x, y only; 61 for a slice)")
    p.add_argument("--at", default=None, metavar="COORD=V,...", help="the slice's other coordinates "
                   "(e.g. z=1.2,rz=0.1; default: the robot's home)")
    p.add_argument("--out", type=flags.out_dir, default=Path("runs"), help="where the map's directory goes")
    try:
        a = p.parse_args(flags.join_negative_values(argv, p))
        robot = PhysicsParams(**flags.given(a, PhysicsParams)).resolve(RobotConfig(**flags.given(a, RobotConfig)))
        if a.grid is None:  # a plane (x, y only): 121 per axis; a slice of more coordinates: 61
            a.grid = 121 if robot.geometry.m == 2 else 61
        if not 5 <= a.grid <= 2001:
            raise ConfigError(f"--grid must be in 5..2001, got {a.grid}")
        if robot.pretension <= 0:
            raise ConfigError("the workspace map needs --pretension > 0 (with none, no tension is distributed)")
        check_writable(a.out)
    except SystemExit as exc:
        return int(exc.code or 0)
    except (ConfigError, OSError) as exc:
        flags.print_error(prog, "error", str(exc))
        return 2
    try:
        with surfaced():  # a signal, however wrapped, ends as interrupted
            try:
                at = dict(kv.split("=", 1) for kv in a.at.split(",")) if a.at else {}
                at = {k.strip(): float(v) for k, v in at.items()}
                if not all(np.isfinite(v) for v in at.values()):
                    raise ValueError
            except ValueError:
                flags.print_error(prog, "error", f"--at must be COORD=V,... with finite numbers, got {a.at!r}")
                return 2
            ws = robot_map(robot, a.grid, at)
            with run_directory(a.out, f"workspace-{utc_stamp()}") as rd:
                write(ws, rd.path)
    except ConfigError as exc:
        flags.print_error(prog, "error", str(exc))
        return 2
    except (KeyboardInterrupt, Interrupted) as exc:  # the run directory, if begun, is marked .failed
        flags.print_error(prog, "interrupted", "nothing complete was written")
        return getattr(exc, "code", 130)
    finite = ws.margin[ws.feasible]
    wc = f"; wrench closure {100 * float(np.mean(ws.closure)):.1f} %" if ws.closure is not None else ""
    flags.safe_print(f"feasible {100 * ws.feasible_fraction:.1f} % of the anchor rectangle{wc}; margin "
                   f"{np.min(finite) if finite.size else float('nan'):.3g} … "
                   f"{np.max(finite) if finite.size else float('nan'):.3g} N; wrote {rd.final}")
    return 0
