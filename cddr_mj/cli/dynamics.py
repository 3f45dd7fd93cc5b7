"""`python -m cddr_mj.dynamics SCENARIO [run options]`: the inverse dynamics of a scenario's
reference on a robot, as a run directory: tensions.csv (t, tension_i, torque_i, feasible on
the record grid), inverse_dynamics.png (the tensions against the band, the wrench) and
report.md (where no tension distribution exists, and the units), beside config.json and
the robot file's copy. Nothing is simulated: the reference's pose, twist and acceleration
go through M ẍ + h = W t (model.dynamics) and the tension method. `--winch torque` adds the
robot file's drive ([winch]: the motor torques τ·r/G); the options are the run command's."""

from __future__ import annotations

import sys

import numpy as np

from cddr_mj.analysis.inverse import inverse_dynamics
from cddr_mj.cli.run import config_from_args, parse
from cddr_mj.core import flags
from cddr_mj.core.errors import ConfigError
from cddr_mj.core.figstyle import save_figure
from cddr_mj.core.rundir import check_writable, run_directory, utc_stamp
from cddr_mj.core.signals import Interrupted, install, surfaced
from cddr_mj.outputs.html import write_index
from cddr_mj.outputs.plots import inverse_dynamics_figure
from cddr_mj.pipeline.experiment import write_config

PROG = "python -m cddr_mj.dynamics"


def report_text(res) -> str:
    geo = res.config.robot.geometry
    rows = [f"# Inverse dynamics: {res.config.scenario.name} on {geo.name}", "",
            f"{res.describe()}.", "",
            f"- robot: {geo.describe()}",
            f"- tension method: {res.config.physics.tension_method}; band [{res.band[0]:g}, {res.band[1]:g}] N",
            f"- drive at each cable: reflected inertia {res.config.physics.winch_armature:g} kg, damping "
            f"{res.config.physics.winch_damping:g} N s/m, friction {res.config.physics.winch_friction:g} N",
            f"- torque_i in tensions.csv: {res.torque_unit}",
            f"- tensions over the run: {np.nanmin(res.tensions):.4g} … {np.nanmax(res.tensions):.4g} N", ""]
    if res.intervals:
        rows += ["| from s | to s |", "|---|---|"] + [f"| {a:.3f} | {b:.3f} |" for a, b in res.intervals] + [""]
    return "\n".join(rows)


def main(argv: list[str] | None = None) -> int:
    if argv is None:
        install()
        flags.tolerant_stdout()
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or argv[0] in ("-h", "--help"):
        flags.safe_print(f"usage: {PROG} SCENARIO [run options]\n\n{__doc__}\nSCENARIO and the run options: "
                         "python -m cddr_mj.run SCENARIO --help")
        return 0
    try:
        with surfaced():  # a signal, however wrapped, ends as interrupted
            a = parse(argv)
            cfg = config_from_args(a)
            check_writable(a.out)
            res = inverse_dynamics(cfg)
            with run_directory(a.out, f"dynamics-{cfg.scenario.name}-{utc_stamp()}") as rd:
                write_config(cfg, rd.path)
                res.to_dataframe().to_csv(rd.path / "tensions.csv", index=False, float_format="%.10g")
                (rd.path / "report.md").write_text(report_text(res))
                save_figure(inverse_dynamics_figure(res), rd.path / "inverse_dynamics.png")
                write_index(rd.path)
    except SystemExit as exc:
        return int(exc.code or 0)
    except (ConfigError, OSError) as exc:
        flags.print_error(PROG, "error", str(exc))
        return 2
    except (KeyboardInterrupt, Interrupted) as exc:
        flags.print_error(PROG, "interrupted", "nothing complete was written")
        return getattr(exc, "code", 130)
    flags.safe_print(f"{res.describe()}; wrote {rd.final}")
    return 0
