"""`python -m cddr_mj.robots {list,show,convert}`: the robot library and the field's files.

    python -m cddr_mj.robots list [--runs]                the library (ours, then the field's): motion, n, mass,
                                                          band, statics at home (--runs: the default square too)
    python -m cddr_mj.robots show NAME|SPEC [--out DIR]    a picture of the robot at home and its statics
    python -m cddr_mj.robots convert SOURCE --out NAME.toml
                                                          caspr:PATH[#SET] or wirex:FILE.wcrfx as our TOML

SOURCE and NAME|SPEC take whatever --robot takes: a library name, FILE.toml, caspr:PATH[#CABLE_SET]
(a CASPR model folder or its bodies/cables pair), wirex:FILE.wcrfx."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from cddr_mj.core import flags
from cddr_mj.core.errors import ConfigError
from cddr_mj.core.figstyle import COLUMN, pyplot, save_figure
from cddr_mj.core.rundir import check_writable, run_directory, utc_stamp
from cddr_mj.model import catenary, formats, sag
from cddr_mj.model.config import RobotConfig
from cddr_mj.model.feasibility import robot_map
from cddr_mj.model.robot import field_library, library, load_robot
from cddr_mj.model.tension import closed_form
from cddr_mj.pipeline import api
from cddr_mj.sim.simulation import SimulationError

PROG = "python -m cddr_mj.robots"


def statics(rob) -> dict:
    """The closed-form statics at home: the tensions, whether they lie in the band, the margin."""
    home = np.asarray(rob.home, dtype=float)
    W = rob.structure_matrix(home)
    t = closed_form(W, rob.gravity_wrench(home), rob.t_min, rob.t_max)
    margin = float(np.min(np.minimum(t - rob.t_min, rob.t_max - t)))
    return {"tensions": t, "taut": bool(margin >= -1e-9), "margin": margin}


def cable_cells(rob) -> list[str]:
    """The robot file's cable data ([cable]: density, EA; "—" for none) and the sag-induced
    pose error at home (model.sag.sag_error: the lengths set for straight massless cables,
    the platform at rest on the heavy ones): its position part in mm (and, for a rigid
    platform, its rotation in mrad); "—" without data or gravity or over caster pulleys (the
    catenary runs from the anchor), or the one reason there is none."""
    if not rob.cable or not rob.cable[0] > 0:
        return ["—", "—"]
    density, ea = rob.cable[:2]
    data = f"{density:g} kg/m, EA {ea:.3g} N" + (" (some cables their own)" if rob.cable_per else "") + (
        "" if rob.cable[4] else " (massless in runs)")
    if rob.cable_per:  # each cable's own
        density, ea = np.array([d for d, _ in rob.cable_per]), np.array([e for _, e in rob.cable_per])
    if not any(rob.gravity):
        return [data, "—"]
    if rob.pulleys:  # () where no cable has one
        return [data, "— (sag over pulleys is not modelled)"]
    try:
        err, _ = sag.sag_error(rob, density, ea)
    except (ValueError, catenary.CatenaryError) as exc:  # the home's straight distribution, or the rest
        return [data, "none: " + str(exc).split(":")[0].replace("|", "/")[:60]]
    mm = 1e3 * float(np.linalg.norm(err[: rob.npos]))
    return [data, f"{mm:.3g}" + (f" ({1e3 * float(np.linalg.norm(err[rob.npos:])):.3g} mrad)" if rob.rigid else "")]


def summary_rows(names) -> list[list[str]]:
    rows = []
    for name in names:
        rob = load_robot(name)
        s = statics(rob)
        ws = robot_map(RobotConfig(name=name), 21)
        rows.append([name, rob.motion, str(rob.n), f"{rob.mass:g}", f"[{rob.t_min:g}, {rob.t_max:g}]",
                     "yes" if s["taut"] else "no", f"{s['margin']:.3g}", f"{100 * ws.feasible_fraction:.1f}",
                     f"{100 * float(np.mean(ws.closure)):.1f}", *cable_cells(rob)])
    return rows


def square_row(name: str, duration: float | None = None) -> list[str]:
    """Whether the robot's default square runs taut (or the one line that refuses it), and
    PI's ISE (all coordinates summed) on the kinematic and the physics plant."""
    kw = {} if duration is None else {"duration": duration}
    try:
        cfg = api.config("square", robot=name, controllers=("pi",), video=False, figures=False, **kw)
        res = api.run(cfg)
    except ConfigError as exc:
        return ["refused: " + str(exc).split(": ", 1)[-1].replace("|", "/")[:140], "", ""]
    except SimulationError as exc:  # the run stopped (the plant ran away): the finding, in its own words
        return ["stopped: " + str(exc).split(": ", 1)[-1].replace("|", "/")[:140], "", ""]
    ise = {p: sum(res.metrics[p]["pi"]["ise"].values()) for p in ("kinematic", "physics")}
    slack = res.metrics["physics"]["pi"].get("slack_after_1s_fraction", 0.0)
    return [f"runs, {100 * slack:.1f} % slack after 1 s" if cfg.physics.taut else "runs (no band)",
            f"{ise['kinematic']:.3g}", f"{ise['physics']:.3g}"]


def show(spec: str, out: Path) -> Path:
    rob = load_robot(spec)
    s = statics(rob)
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(COLUMN * 1.3, COLUMN * 1.1))
    A = rob.A
    P = rob.attachment_points(np.asarray(rob.home, dtype=float))
    ws = robot_map(RobotConfig(name=spec), 41)
    ax.contourf(ws.x, ws.y, ws.feasible.astype(float), levels=[0.5, 1.5], colors=["#cfe8cf"])
    for path, t in zip(rob.cable_paths(np.asarray(rob.home, dtype=float)), s["tensions"]):  # over any pulley's arc
        ax.plot(path[:, 0], path[:, 1], color="0.2" if rob.t_min <= t <= rob.t_max else "r", lw=0.8)
    ax.plot(A[:, 0], A[:, 1], "s", color="0.4", ms=3)
    ax.fill(*P[np.argsort(np.arctan2(*(P[:, :2] - P[:, :2].mean(0)).T[::-1]))][:, :2].T, color="tab:blue", alpha=0.6)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title(f"{rob.name}: {rob.motion}, {rob.n} cables, {rob.mass:g} kg; home tensions "
                 f"{s['tensions'].min():.3g} … {s['tensions'].max():.3g} N in [{rob.t_min:g}, {rob.t_max:g}]\n"
                 f"(x-y view; green: the wrench-feasible slice at home, {100 * ws.feasible_fraction:.1f} %)", fontsize=6)
    with run_directory(out, f"robot-{rob.name}-{utc_stamp()}") as rd:
        save_figure(fig, rd.path / "robot.png")
        lines = [f"# {rob.name}", "", rob.describe(), "", f"source: {rob.source}", "",
                 "| cable | anchor | attachment | tension at home N |", "|---|---|---|---|"]
        lines += [f"| {i + 1} | {tuple(round(float(v), 4) for v in a)} | {tuple(round(float(v), 4) for v in b)} | "
                  f"{t:.4g} |" for i, (a, b, t) in enumerate(zip(rob.A, rob.B, s["tensions"]))]
        lines += ["", f"closed-form statics at home: {'within' if s['taut'] else 'outside'} the band, margin "
                  f"{s['margin']:.4g} N", ""]
        (rd.path / "report.md").write_text("\n".join(lines))
    return rd.final


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    p = flags.Parser(prog=PROG, description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter,
                     epilog="exit codes: 0 done, 2 bad input")
    sub = p.add_subparsers(dest="command", required=True, metavar="{list,show,convert}")
    lp = sub.add_parser("list", help="the library's robots and their statics at home")
    lp.add_argument("--runs", action="store_true", help="also run each robot's default square (PI, both plants): "
                    "whether it runs taut, and its ISE")
    lp.add_argument("--duration", type=flags.finite_float("--duration"), default=None, help="with --runs: the square's duration, s (default: the scenario's)")
    sp = sub.add_parser("show", help="a picture of a robot and its statics at home")
    sp.add_argument("robot")
    sp.add_argument("--out", type=flags.out_dir, default=Path("runs"))
    cp = sub.add_parser("convert", help="a CASPR model or a WireX file as our robot file")
    cp.add_argument("source")
    cp.add_argument("--out", type=Path, required=True, metavar="NAME.toml")
    cp.add_argument("--name", default=None, help="the robot's name (default: the file's stem, NAME)")
    cp.add_argument("--source", dest="source_text", default=None, metavar="TEXT",
                    help="where the files come from, for the file's `source` (default: the files' own names)")
    try:
        a = p.parse_args(argv)
        if a.command == "list":
            header = ["robot", "motion", "n", "mass kg", "band N", "home taut (closed form)", "margin N",
                      "wrench-feasible % (home slice)", "wrench closure %", "cable data", "sag at home mm"]
            names = library() + field_library()
            rows = summary_rows(names)
            if a.runs:
                header += ["default square (physics)", "PI ISE kinematic", "PI ISE physics"]
                rows = [r + square_row(n, a.duration) for r, n in zip(rows, names)]
            flags.safe_print("| " + " | ".join(header) + " |\n|" + "---|" * len(header) + "\n"
                             + "\n".join("| " + " | ".join(r) + " |" for r in rows))
            return 0
        if a.command == "show":
            check_writable(a.out)
            flags.safe_print(f"wrote {show(a.robot, a.out)}")
            return 0
        if not a.source.startswith(("caspr:", "wirex:")):
            raise ConfigError(f"convert {a.source}: give caspr:PATH[#SET] or wirex:FILE.wcrfx")
        load_robot(a.source)  # every check a robot file gets, before anything is written
        if a.out.suffix != ".toml":
            raise ConfigError(f"--out {a.out}: name a NAME.toml")
        table = formats.read_foreign(a.source)
        table["name"] = a.name or a.out.stem
        if a.source_text:
            table["source"] = a.source_text
        text = formats.to_toml(table)
        a.out.parent.mkdir(parents=True, exist_ok=True)
        tmp = a.out.with_name(f".{a.out.name}.partial")
        tmp.write_text(text)
        tmp.replace(a.out)
        load_robot(str(a.out))  # the file written reads back as the same robot
    except SystemExit as exc:
        return int(exc.code or 0)
    except (ConfigError, OSError) as exc:
        flags.print_error(PROG, "error", str(exc))
        return 2
    flags.safe_print(f"wrote {a.out}")
    return 0
