"""Command line: `python -m cddr_mj.run {step,square,waypoints,timed,custom,paper,tune}`.

The scenario subcommands share one set of options, derived from the configuration
dataclasses and from the Params of every registered part (see cddr_mj.core.flags)."""

from __future__ import annotations

import dataclasses as dc
import argparse
import sys
from pathlib import Path

from cddr_mj.core import flags
from cddr_mj.core.documents import read_document
from cddr_mj.model.config import (
    OutputConfig,
    RobotConfig,
    RunConfig,
    ScenarioConfig,
    TimingConfig,
    VideoConfig,
    DEFAULT_CONTROLLERS,
    DEFAULT_PLANTS,
)
from cddr_mj.core.errors import ConfigError, PluginError
from cddr_mj.core.registry import controllers, plants, references
from cddr_mj.pipeline.api import config as build_config
from cddr_mj.outputs.rendering import GLUnavailable, check_mujoco_gl, select_backend
from cddr_mj.core.rundir import check_writable, failure_dir, os_error_line, utc_stamp
from cddr_mj.core.signals import EXIT, Interrupted, exit_now, install, surfaced
from cddr_mj.sim.simulation import SimulationError
from cddr_mj.pipeline.experiment import execute, has_video_plant, validate, video_without_gl, warm_controllers
from cddr_mj.studies.paper import run_paper
from cddr_mj.core.resources import check_ffmpeg, drop_unused_gl
from cddr_mj.studies.tune import main as tune_main

PROG = "python -m cddr_mj.run"
EXIT_CODES = "exit codes: 0 done, 1 run failed (a .failed directory says why), 2 bad input, 130 interrupted"


def _size(text: str) -> tuple[int, int]:
    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected WxH such as 640x480, got {text!r}") from None
    return (w, h)


def _split(text: str | None) -> list[str]:
    return [c.strip() for c in (text or "").split(",") if c.strip()]


def _prescan(argv: list[str]) -> None:
    """Load the user classes named by --controllers, --plant and --reference before the
    parser is built, so that their own flags exist."""
    wanted = {"--controllers": controllers, "--plant": plants, "--reference": references}
    for i, tok in enumerate(argv):
        name, _, val = tok.partition("=")
        if name in wanted:
            val = val if _ else (argv[i + 1] if i + 1 < len(argv) else "")
            for spec in _split(val):
                if ":" in spec:
                    wanted[name].resolve(spec)


def plant_specs(text: str) -> tuple[str, ...]:
    return DEFAULT_PLANTS if text == "both" else tuple(_split(text))


def run_options() -> argparse.ArgumentParser:
    """The options every scenario subcommand takes."""
    p = argparse.ArgumentParser(add_help=False)
    done: set[str] = set()
    s = p.add_argument_group("scenario (reference)")
    flags.add_flags(s, [ScenarioConfig] + [references.params_class(n) for n in references.names()], done)
    s.add_argument("--points-file", type=Path, default=None, help="JSON list of [x, y] waypoints, m")
    s.add_argument("--reference", default=None, metavar="SPEC",
                   help="custom: a reference class, path/to/file.py:ClassName or package.module:ClassName")
    c = p.add_argument_group("controllers")
    c.add_argument("--controllers", default=",".join(DEFAULT_CONTROLLERS),
                   help=f"comma-separated: {','.join(controllers.names())}, or your class as path/to/file.py:ClassName "
                        "or package.module:ClassName")
    flags.add_flags(c, [controllers.params_class(n) for n in controllers.names()] + [TimingConfig], done)
    c.add_argument("--set", action="append", default=None, metavar="NAME.FIELD=VALUE",
                   help="one parameter of one controller, plant or reference, e.g. smc.lam=0.7 (repeatable; wins over the flags)")
    c.add_argument("--params", type=Path, default=None, metavar="FILE",
                   help="JSON or TOML file {name: {field: value}} of controller, plant or reference parameters")
    m = p.add_argument_group("plants and model")
    m.add_argument("--plant", default="both",
                   help=f"{', '.join(plants.names())}, both (= {','.join(DEFAULT_PLANTS)}), a comma-separated list, "
                        "or your class as path/to/file.py:ClassName")
    flags.add_flags(m, [RobotConfig] + [plants.params_class(n) for n in plants.names()], done)
    o = p.add_argument_group("output")
    o.add_argument("--out", type=flags.out_dir, default=Path("runs"), help="where run directories go")
    flags.add_flags(o, [VideoConfig, OutputConfig], done)
    v0 = VideoConfig()
    o.add_argument("--size", type=_size, default=None, metavar="WxH", help=f"video size, pixels (default: {v0.width}x{v0.height})")
    o.add_argument("--quiet", action="store_true", help="no progress bars or tables (the line naming the run "
                   "directory stays)")
    o.add_argument("--workers", type=flags.integer, default=None, help="processes for the runs (default: all cores)")
    return p


def build_parser(argv: list[str] | None = None) -> argparse.ArgumentParser:
    if argv:
        _prescan(list(argv))
    common = run_options()
    fmt = argparse.RawDescriptionHelpFormatter
    p = flags.Parser(
        prog=PROG,
        description=(
            "Simulate a cable robot (the paper's planar 4-cable robot, or --robot NAME|FILE.toml) under the paper's "
            "PI, SMC and Fuzzy-SMC controllers (and yours) "
            "on the kinematic-ideal and the MuJoCo physics plant, print ISE tables shaped like the paper's "
            "Tables 4/5, and write a run directory (config.json, metrics.json, report.md, trajectories.npz, "
            "figures, video.mp4)."
        ),
        epilog=EXIT_CODES + "\n\noptions of every scenario subcommand:\n"
        + "\n".join(common.format_help().splitlines()[1:]),
        formatter_class=fmt,
    )
    sub = p.add_subparsers(dest="command", required=True, metavar="{" + ",".join([*references.names(), "custom", "paper", "tune"]) + "}")
    for name in references.names():
        cls = references.get(name)
        sub.add_parser(name, parents=[common], help=getattr(cls, "help", name), description=getattr(cls, "help", name),
                       epilog=EXIT_CODES, formatter_class=fmt)
    sub.add_parser("custom", parents=[common], help="custom: your reference class, --reference path/to/file.py:ClassName",
                   epilog=EXIT_CODES, formatter_class=fmt)
    pp = sub.add_parser("paper", help="paper: both tests, the paper's three controllers, its tables side by side",
                        epilog=EXIT_CODES, formatter_class=fmt)
    pp.add_argument("--duration", type=flags.finite_float("--duration"), default=None, help="simulated time per test, s (default 110)")
    pp.add_argument("--tune-evals", type=flags.integer, default=16, help="runs allowed to each Powell search (0: no tuning)")
    pp.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    pp.add_argument("--quiet", action="store_true", help="no progress output or tables")
    pp.add_argument("--out", type=flags.out_dir, default=Path("runs"), help="where run directories go")
    pp.add_argument("--workers", type=flags.integer, default=None, help="processes (default: all cores)")
    sub.add_parser("tune", help="tune: gains by lowest ISE (python -m cddr_mj.run tune --help)", add_help=False)
    return p


def _owner(name: str, cfg_names: dict[str, tuple]) -> tuple:
    for kind, (reg, names) in cfg_names.items():
        if name in names:
            return kind, reg
    raise ConfigError(f"--set/--params name {name!r} is none of the chosen controllers, plants or reference "
                      f"({', '.join(n for _, names in cfg_names.values() for n in names)})")


def refuse_unused_flags(a: argparse.Namespace, ref_name: str, ctrl_names, pl_names) -> None:
    """The rule for flags of parts a run does not use (README, Options): refused by name. A
    flag that sets a field only of controllers, references or plants that are not chosen (e.g.
    --delta with --controllers pi, --hold-at on step) would silently do nothing."""

    chosen = {references.params_class(ref_name), *(controllers.params_class(n) for n in ctrl_names),
              *(plants.params_class(n) for n in pl_names)}
    used = {f.metadata.get("flag") for cls in chosen if cls is not None for f in dc.fields(cls)}
    owners: dict[str, list[str]] = {}
    for reg in (controllers, references, plants):
        for n in reg.names():
            cls = reg.params_class(n)
            if cls is None or cls in chosen:
                continue
            for f in dc.fields(cls):
                flag = f.metadata.get("flag")
                if flag and flag not in used and f.name in flags.given(a, cls):
                    owners.setdefault(flag, []).append(n)
    if owners:
        flag, names = next(iter(sorted(owners.items())))
        raise ConfigError(f"{flag} sets a parameter of {', '.join(sorted(set(names)))}, which this run does not use "
                          f"(scenario {ref_name}, controllers {','.join(ctrl_names)}); drop it or choose one of them")
    ref_cls = references.params_class(ref_name)
    if a.points_file is not None and "points" not in ({f.name for f in dc.fields(ref_cls)} if ref_cls else set()):
        raise ConfigError(f"--points-file is for the waypoints scenario, not {ref_name}")


def config_from_args(a: argparse.Namespace) -> RunConfig:
    """The RunConfig of parsed scenario options."""
    if a.command == "custom":
        if not a.reference:
            raise ConfigError("custom needs --reference path/to/file.py:ClassName (or package.module:ClassName)")
        kind = a.reference
    else:
        if a.reference:
            raise ConfigError(f"--reference is for the custom subcommand, not {a.command}")
        kind = a.command
    ref_name = references.resolve(kind)
    ctrl_specs = tuple(_split(a.controllers))
    if not ctrl_specs:
        raise ConfigError("choose at least one controller with --controllers")
    ctrl_names = tuple(controllers.resolve(c) for c in ctrl_specs)
    pl_specs = plant_specs(a.plant)
    if not pl_specs:
        raise ConfigError("choose at least one plant with --plant")
    pl_names = tuple(plants.resolve(p) for p in pl_specs)

    refuse_unused_flags(a, ref_name, ctrl_names, pl_names)
    extra: dict[str, dict] = {}
    for name, vals in flags.read_params_file(a.params).items():
        extra.setdefault(name, {}).update(vals)
    for name, vals in flags.parse_assignments(a.set).items():
        extra.setdefault(name, {}).update(vals)
    owners = {"controller": (controllers, ctrl_names), "plant": (plants, pl_names), "reference": (references, (ref_name,))}
    for name in extra:
        _owner(name, owners)

    # every part's values, flags first and --params/--set over them, through the one builder
    own = {}
    for reg, names in ((controllers, ctrl_names), (plants, pl_names)):
        for name in names:
            cls = reg.params_class(name)
            own[name] = {**flags.given(a, cls), **flags.typed_values(cls, name, extra.get(name, {}))}
    ref_cls = references.params_class(ref_name)
    own[ref_name] = flags.given(a, ref_cls)
    if a.points_file is not None:
        own[ref_name]["points"] = _load_points(a.points_file)
    own[ref_name].update(flags.typed_values(ref_cls, ref_name, extra.get(ref_name, {})))
    video_vals = flags.given(a, VideoConfig)
    if a.size is not None:
        video_vals["width"], video_vals["height"] = a.size
    return build_config(kind, controllers=ctrl_specs, plants=pl_specs, params=own, **flags.given(a, RobotConfig),
                      **flags.given(a, ScenarioConfig), **flags.given(a, TimingConfig), **video_vals,
                      **flags.given(a, OutputConfig))


def _load_points(path: Path) -> tuple[tuple[float, float], ...]:
    data = read_document(path, "--points-file", "json")
    try:
        return tuple((float(x), float(y)) for x, y in data)
    except (ValueError, TypeError):
        raise ConfigError(f"--points-file {path} must hold a JSON list of [x, y] pairs") from None


def parse(argv: list[str]) -> argparse.Namespace:
    parser = build_parser(argv)
    return parser.parse_args(flags.join_negative_values(argv, parser))


def main(argv: list[str] | None = None) -> int:

    in_main = argv is None
    if in_main:
        install()  # SIGINT, SIGTERM, SIGHUP -> Interrupted: one clean failure path
        flags.tolerant_stdout()
    try:
        rc = _main(argv)
        if in_main and rc in EXIT.values():  # an interrupt handled inside (paper, tune): end the same way
            exit_now(rc)
        return rc
    except Interrupted as exc:
        flags.print_error(PROG, "interrupted", f"{exc}; any run directory is marked .failed")
        if in_main:
            exit_now(exc.code)  # no interpreter shutdown: it may hang on, or trace from, a torn-down pool
        return exc.code
    except KeyboardInterrupt:
        flags.print_error(PROG, "interrupted", "any run directory is marked .failed")
        if in_main:
            exit_now(130)
        return 130


def _main(argv: list[str] | None = None) -> int:

    argv = list(sys.argv[1:] if argv is None else argv)
    if argv and argv[0] == "tune":

        return tune_main(argv[1:], prog=f"{PROG} tune")
    try:
        a = parse(argv)
    except SystemExit as exc:  # --help
        return int(exc.code or 0)
    except ConfigError as exc:
        flags.print_error(PROG, "error", str(exc))
        return 2
    try:
        with surfaced():  # a signal, however wrapped, ends as interrupted
            if a.command == "paper":

                return run_paper(a)
            cfg = config_from_args(a)

            video = cfg.output.video.enabled and has_video_plant(cfg)
            if not video:
                drop_unused_gl()
            check_writable(a.out)
            validate(cfg, a.out)  # resources (the disk of --out too), then the workspace
            if a.workers is not None and a.workers < 1:
                raise ConfigError(f"--workers must be >= 1, got {a.workers}")
            if video:
                check_mujoco_gl()  # a MUJOCO_GL MuJoCo would refuse: one line (without video it is dropped)
                check_ffmpeg()

                try:
                    backend = select_backend(meanwhile=lambda: warm_controllers(cfg))  # before MuJoCo is first imported
                    how = f"MuJoCo renders the backdrop ({backend or 'GL'})"
                except GLUnavailable as exc:  # the paper's robot: the 2-D path; robot files: refused
                    video_without_gl(cfg, str(exc))
                    how = "no GL backend: the 2-D path (OpenCV) draws the backdrop too"
                if not a.quiet:
                    flags.safe_print_err(f"[video] {how}")
            path, results = execute(cfg, a.out, quiet=a.quiet, workers=a.workers)
    except (ConfigError, OSError, GLUnavailable, SimulationError) as exc:
        # bad input, an unwritable --out, no GL backend, or a run that stopped; any run
        # directory already made is marked .failed
        kind = "run failed" if isinstance(exc, SimulationError) else "error"
        flags.print_error(PROG, kind, os_error_line(exc, Path(a.out)) if isinstance(exc, OSError) else str(exc))
        return 1 if isinstance(exc, SimulationError) else 2
    except PluginError as exc:  # a user's part failed in its own code: named, its traceback in error.txt
        where = failure_dir(exc, Path(a.out), f"{a.command}-{utc_stamp()}")
        flags.print_error(PROG, "plug-in failed", f"{exc} " + (f"(traceback in {where / 'error.txt'})" if where
                                                               else "(no traceback kept: --out is not writable)"))
        return 1
    except Exception as exc:  # a bug, not bad input: one line here, the traceback in error.txt
        where = failure_dir(exc, Path(a.out), f"{a.command}-{utc_stamp()}")
        flags.print_error(PROG, "internal error", f"{type(exc).__name__}: {exc} " +
                          (f"(traceback in {where / 'error.txt'})" if where else "(no traceback kept: --out is not writable)"))
        return 1
    # --quiet drops the tables, not where the run went, nor what a run could not serve
    flags.safe_print(*([] if a.quiet else [results.report()]), f"wrote {path}")
    for line in results.warnings():
        flags.safe_print_err(f"{PROG}: warning: {line}")
    return 0
