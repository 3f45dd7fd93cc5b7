"""Command line: `python -m cddr_mj.run {step,square,waypoints,paper}`."""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

from .config import CONTROLLERS, ConfigError, GainsConfig, RobotConfig, RunConfig, ScenarioConfig, TimingConfig, VideoConfig

PROG = "python -m cddr_mj.run"


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one line, no usage dump
        raise ConfigError(f"{message} (see --help)")


def _pair(text: str) -> tuple[float, float]:
    try:
        x, y = (float(v) for v in text.replace(",", " ").split())
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected 'X,Y', got {text!r}") from None
    return (x, y)


def _size(text: str) -> tuple[int, int]:
    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected WxH such as 640x480, got {text!r}") from None
    return (w, h)


def _points(text: str) -> tuple[tuple[float, float], ...]:
    return tuple(_pair(p) for p in text.split(";") if p.strip())


def build_parser() -> argparse.ArgumentParser:
    g0, r0, t0, s0, v0 = GainsConfig(), RobotConfig(), TimingConfig(), ScenarioConfig(), VideoConfig()
    p = _Parser(
        prog=PROG,
        description=(
            "Simulate the planar 4-cable robot under the paper's PI, SMC and Fuzzy-SMC "
            "controllers on the kinematic-ideal and the MuJoCo physics plant, print ISE tables "
            "shaped like the paper's Tables 4/5, and write a run directory "
            "(config.json, metrics.json, report.md, trajectories.npz, figures, video.mp4)."
        ),
        formatter_class=argparse.ArgumentDefaultsHelpFormatter,
    )
    p.add_argument("scenario", choices=["step", "square", "waypoints", "paper"],
                   help="step: (0,0) to the target; square: one lap of a square; waypoints: your "
                        "points; paper: both tests, all controllers, the paper's tables side by side")
    s = p.add_argument_group("scenario")
    s.add_argument("--duration", type=float, default=s0.duration, help="simulated time, s (rounded to whole sample periods)")
    s.add_argument("--start", type=_pair, default=s0.start, metavar="X,Y", help="initial effector position, m")
    s.add_argument("--target", type=_pair, default=s0.target, metavar="X,Y", help="step target, m")
    s.add_argument("--side", type=float, default=s0.side, help="square side, m")
    s.add_argument("--center", type=_pair, default=s0.center, metavar="X,Y", help="square centre, m")
    s.add_argument("--direction", choices=["ccw", "cw"], default=s0.direction, help="square direction")
    s.add_argument("--points", type=_points, default=None, metavar="'X,Y;X,Y;...'", help="waypoints, m")
    s.add_argument("--points-file", type=Path, default=None, help="JSON list of [x, y] waypoints, m")
    s.add_argument("--path-speed", type=float, default=s0.speed, help="waypoint path speed, m/s")
    c = p.add_argument_group("controllers")
    c.add_argument("--controllers", default=",".join(CONTROLLERS), help="comma-separated, from " + ",".join(CONTROLLERS))
    c.add_argument("--kp", type=float, default=g0.kp)
    c.add_argument("--ki", type=float, default=g0.ki)
    c.add_argument("--lam", type=float, default=g0.lam, help="sliding-surface lambda")
    c.add_argument("--k1", type=float, default=g0.k1, help="switching gain")
    c.add_argument("--delta", type=float, default=g0.delta, help="sigmoid boundary width")
    c.add_argument("--smc-switch", choices=["sigmoid", "sign"], default=g0.smc_switch, help="SMC switching term: Eq. 24 or Eq. 17")
    c.add_argument("--fuzzy-law", choices=["sigmoid", "direct"], default=g0.fuzzy_law,
                   help="Fuzzy-SMC switching term: k1*s/(|s|+delta) with s = s_F, or s_F itself")
    c.add_argument("--fuzzy-backend", choices=["fast", "skfuzzy"], default=g0.fuzzy_backend,
                   help="fast numpy evaluator, or scikit-fuzzy's compute() (slow reference)")
    c.add_argument("--fuzzy-points", type=int, default=g0.fuzzy_output_points, help="samples of the output universe")
    c.add_argument("--ts", type=float, default=t0.ts, help="controller sample period, s (multiple of --timestep)")
    c.add_argument("--integral-rule", choices=["forward", "backward", "trapezoid"], default=t0.integral_rule,
                   help="discrete integral of the error")
    m = p.add_argument_group("plants and model")
    m.add_argument("--plant", choices=["kinematic", "physics", "both"], default="both")
    m.add_argument("--mass", type=float, default=r0.mass, help="effector mass, kg")
    m.add_argument("--kv", type=float, default=r0.kv, help="winch velocity-servo gain, N/(m/s)")
    m.add_argument("--force-limit", type=float, default=r0.force_limit, help="largest winch pull, N")
    m.add_argument("--timestep", type=float, default=r0.timestep, help="physics step, s")
    o = p.add_argument_group("output")
    o.add_argument("--out", type=Path, default=Path("runs"), help="where run directories go")
    o.add_argument("--no-video", action="store_true", help="skip the video")
    o.add_argument("--video-per-controller", action="store_true", help="also write video_<controller>.mp4")
    o.add_argument("--fps", type=int, default=v0.fps, help="video frames per second")
    o.add_argument("--speed", type=float, default=v0.speed, help="video playback speed-up")
    o.add_argument("--size", type=_size, default=(v0.width, v0.height), metavar="WxH", help="video size, pixels")
    o.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    o.add_argument("--dense-every", type=int, default=10, help="keep every Nth physics step in trajectories.npz")
    o.add_argument("--quiet", action="store_true", help="no progress bars or tables")
    o.add_argument("--tune-evals", type=int, default=16, help="paper: runs allowed to each Powell search (0: no tuning)")
    return p


def _load_points(path: Path) -> tuple[tuple[float, float], ...]:
    try:
        data = json.loads(path.read_text())
        return tuple((float(x), float(y)) for x, y in data)
    except OSError as exc:
        raise ConfigError(f"cannot read --points-file {path}: {exc.strerror}") from None
    except (ValueError, TypeError):
        raise ConfigError(f"--points-file {path} must hold a JSON list of [x, y] pairs") from None


def config_from_args(a: argparse.Namespace, kind: str | None = None) -> RunConfig:
    for name in ("kp", "ki", "lam", "k1", "delta", "ts", "mass", "kv", "force_limit", "timestep", "duration"):
        v = getattr(a, name)
        if not math.isfinite(v):
            raise ConfigError(f"--{name.replace('_', '-')} must be a finite number, got {v}")
    points = a.points or ()
    if a.points_file is not None:
        points = _load_points(a.points_file)
    scenario = ScenarioConfig(
        kind=kind or a.scenario, duration=a.duration, start=a.start, target=a.target, side=a.side,
        center=a.center, direction=a.direction, waypoints=points, speed=a.path_speed,
    )
    gains = GainsConfig(
        kp=a.kp, ki=a.ki, lam=a.lam, k1=a.k1, delta=a.delta, smc_switch=a.smc_switch,
        fuzzy_law=a.fuzzy_law, fuzzy_backend=a.fuzzy_backend, fuzzy_output_points=a.fuzzy_points,
    )
    robot = RobotConfig(mass=a.mass, kv=a.kv, force_limit=a.force_limit, timestep=a.timestep)
    timing = TimingConfig(ts=a.ts, integral_rule=a.integral_rule)
    video = VideoConfig(
        enabled=not a.no_video, fps=a.fps, speed=a.speed, width=a.size[0], height=a.size[1],
        per_controller=a.video_per_controller,
    )
    plants = ("kinematic", "physics") if a.plant == "both" else (a.plant,)
    controllers = tuple(c.strip() for c in a.controllers.split(",") if c.strip())
    return RunConfig(
        scenario=scenario, robot=robot, gains=gains, timing=timing, video=video,
        controllers=controllers, plants=plants, figures=not a.no_figures, dense_every=a.dense_every,
    )


def main(argv: list[str] | None = None) -> int:
    from .rendering import GLUnavailable
    from .rundir import check_writable
    from .simulation import SimulationError

    try:
        a = build_parser().parse_args(argv)
    except SystemExit as exc:  # --help
        return int(exc.code or 0)
    except ConfigError as exc:
        print(f"{PROG}: error: {exc}", file=sys.stderr)
        return 2
    try:
        if a.scenario == "paper":
            from .paper import run_paper

            return run_paper(a)
        cfg = config_from_args(a)
        from .experiment import execute, validate

        validate(cfg)
        check_writable(a.out)
        if cfg.video.enabled and "physics" in cfg.plants:
            from .rendering import select_backend

            select_backend()  # before MuJoCo is first imported
        path, results = execute(cfg, a.out, quiet=a.quiet)
    except (ConfigError, OSError, GLUnavailable, SimulationError) as exc:
        # bad input, an unwritable --out, no GL backend, or a run that stopped; any run
        # directory already made is marked .failed
        kind = "run failed" if isinstance(exc, SimulationError) else "error"
        print(f"{PROG}: {kind}: {exc}", file=sys.stderr)
        return 1 if isinstance(exc, SimulationError) else 2
    except KeyboardInterrupt:
        print(f"{PROG}: interrupted; the run directory is marked .failed", file=sys.stderr)
        return 130
    except Exception as exc:  # a bug, not bad input: one line here, the traceback in error.txt
        print(f"{PROG}: internal error: {type(exc).__name__}: {exc} (traceback in the run's .failed/error.txt)",
              file=sys.stderr)
        return 1
    if not a.quiet:
        print(results.report())
        print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
