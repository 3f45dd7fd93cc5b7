"""Gain tuning by lowest ISE, the paper's "trial and error until achieving the lowest ISE
index" done properly: a coarse grid over two gains, then a bounded Powell search from the
best grid point. Independent runs go through a concurrent.futures.Executor (processes by
default, one per core), so a distributed executor can be dropped in.

    python -m cddr_mj.run tune step --controller pi [--plant kinematic] [--gains kp,ki]
    (also python -m cddr_mj.tune ...)

The tunable gains and their bounds are the controller class's `tunable`; any registered
controller or user class (path/to/file.py:ClassName) can be tuned.
"""

from __future__ import annotations

import argparse
import concurrent.futures as cf
import dataclasses
import os
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Sequence

import numpy as np

from cddr_mj.model.config import ConfigError, RunConfig, ScenarioConfig
from cddr_mj.model.robot import DEFAULT_ROBOT
from cddr_mj.core.registry import controllers, ideal_plant, plants, references
from cddr_mj.analysis.metrics import ise, metrics
from cddr_mj.core.figstyle import COLUMN, pyplot, save_figure
from cddr_mj.core.rundir import RunDir, utc_stamp
from cddr_mj.core.signals import Interrupted, child_init, install, surfaced
from cddr_mj.sim.simulation import SimulationError, simulate
from cddr_mj.studies.study import parse_spec_light, sample_config
from cddr_mj.core import flags
from cddr_mj.studies import study
from cddr_mj.pipeline.api import config as api_config
from cddr_mj.pipeline.experiment import validate
from cddr_mj.core.lazy import optimize

PENALTY = 1e3  # objective of a run that fails (runaway)


@dataclass(frozen=True)
class Objective:
    """ISE of one run as a function of some gains; picklable, so processes can run it.
    With `target` (per-axis ISE), the objective is instead the squared log-distance to it:
    the gains that reproduce given numbers."""

    config: dict  # RunConfig.to_dict()
    controller: str
    plant: str
    names: tuple[str, ...]
    target: tuple[float, float] | None = None

    def __call__(self, values: Sequence[float]) -> float:

        cfg = RunConfig.from_dict(self.config)
        try:
            cfg = cfg.replace_params(self.controller, **{n: float(v) for n, v in zip(self.names, values)})
            tr = simulate(cfg, self.controller, self.plant)
        except (SimulationError, ConfigError):
            return PENALTY
        per_axis = ise(tr.t_dense, tr.error_dense)
        if self.target is None:
            return float(per_axis.sum())
        return float(np.sum(np.log(per_axis / np.asarray(self.target)) ** 2))


@dataclass(frozen=True)
class RobustObjective:
    """A study statistic of ISE (x + y) over an uncertainty set, as a function of some gains:
    every sample of `spec` (study.Spec as a dict) run with the gains set; statistic
    "mean" or "p95". The samples are the same for every evaluation (common random numbers)."""

    spec: dict
    controller: str
    scenario: str
    plant: str
    names: tuple[str, ...]
    statistic: str = "mean"

    def __call__(self, values: Sequence[float]) -> float:

        spec = parse_spec_light(self.spec)
        base = dict(spec.base)
        base.update({f"controller.{self.controller}.{n}": float(v) for n, v in zip(self.names, values)})
        spec = dataclasses.replace(spec, base=base, controllers=(self.controller,), plants=(self.plant,),
                                   scenarios=(self.scenario,))
        ise = []
        for i in range(spec.n_samples):
            try:
                m = metrics(simulate(sample_config(spec, self.scenario, i), self.controller, self.plant))
                ise.append(m["ise"]["x"] + m["ise"]["y"])
            except (SimulationError, ConfigError):
                ise.append(PENALTY)
        return float(np.mean(ise) if self.statistic == "mean" else np.percentile(ise, 95))


@dataclass(frozen=True)
class TuneResult:
    names: tuple[str, ...]
    best: dict[str, float]
    best_value: float
    evaluations: int
    grid_axes: tuple[tuple[float, ...], ...]
    grid_values: tuple[tuple[float, ...], ...]  # [i][j]: names[0] = axes[0][i], names[1] = axes[1][j]
    start: dict[str, float]

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)


def minimise(
    objective: Callable[[Sequence[float]], float],
    names: Sequence[str],
    bounds: Sequence[tuple[float, float]],
    fixed: Sequence[float] | None = None,
    grid: int = 5,
    max_evals: int = 40,
    executor: cf.Executor | None = None,
    progress: Callable[[int, float], None] | None = None,
) -> TuneResult:
    """Grid over the first two names (the rest held at `fixed`), then bounded Powell over
    all names from the best grid point. Deterministic for a deterministic objective.
    `progress(evaluations, best)` is called after each evaluation."""

    names = tuple(names)
    lo = np.array([b[0] for b in bounds], dtype=float)
    hi = np.array([b[1] for b in bounds], dtype=float)
    base = np.array(fixed if fixed is not None else (lo + hi) / 2, dtype=float)
    axes = [np.linspace(lo[i], hi[i], grid) for i in range(min(2, len(names)))]
    points = []
    for a in axes[0]:
        for b in (axes[1] if len(axes) > 1 else [None]):
            p = base.copy()
            p[0] = a
            if b is not None:
                p[1] = b
            points.append(p)
    values: list[float] = []
    for v in (map(objective, points) if executor is None else executor.map(objective, points)):
        values.append(v)
        if progress is not None:
            progress(len(values), min(values))
    k = int(np.argmin(values))
    x0 = points[k]
    count = [len(points)]
    seen: dict[tuple, float] = {tuple(p): v for p, v in zip(points, values)}

    def f(x):
        x = np.clip(x, lo, hi)
        key = tuple(x)
        if key not in seen:
            seen[key] = objective(x)
            count[0] += 1
            if progress is not None:
                progress(count[0], min(seen.values()))
        return seen[key]

    res = optimize.minimize(f, x0, method="Powell", bounds=list(zip(lo, hi)),
                   options={"maxfev": max(1, max_evals), "xtol": 1e-4, "ftol": 1e-6})
    x = np.clip(res.x, lo, hi)
    best_value = f(x)
    if values[k] < best_value:
        x, best_value = x0, values[k]
    shape = (len(axes[0]), len(axes[1]) if len(axes) > 1 else 1)
    return TuneResult(
        names=names,
        best={n: float(v) for n, v in zip(names, x)},
        best_value=float(best_value),
        evaluations=count[0],
        grid_axes=tuple(tuple(map(float, a)) for a in axes),
        grid_values=tuple(tuple(map(float, row)) for row in np.reshape(values, shape)),
        start={n: float(v) for n, v in zip(names, x0)},
    )


def default_executor(workers: int | None = None) -> cf.Executor:

    return cf.ProcessPoolExecutor(max_workers=workers or os.cpu_count() or 1, initializer=child_init)


def tune(cfg: RunConfig, controller: str, plant: str | None = None, names: Sequence[str] | None = None,
         grid: int = 5, max_evals: int = 40, executor: cf.Executor | None = None,
         target: tuple[float, float] | None = None,
         progress: Callable[[int, float], None] | None = None) -> TuneResult:
    """Tune `names` (default: all of the controller's tunable gains) within the bounds its
    class declares."""
    name = controllers.resolve(controller)
    plant = plant or ideal_plant()
    bounds = controllers.tunable(name)
    if not bounds:
        raise ConfigError(f"{name} declares no tunable gains (a class attribute tunable = {{gain: (low, high)}})")
    names = tuple(names or bounds)
    for n in names:
        if n not in bounds:
            raise ConfigError(f"{name} has no tunable gain {n!r}; choose from {','.join(bounds)}")
    obj = Objective(cfg.to_dict(), name, plant, names, target)
    fixed = [getattr(cfg.params_of(name), n) for n in names]
    return minimise(obj, names, [bounds[n] for n in names], fixed, grid, max_evals, executor, progress)


def landscape_figure(result: TuneResult, path: Path, title: str) -> Path | None:
    if len(result.grid_axes) < 2:
        return None

    plt = pyplot()
    a, b = result.grid_axes
    z = np.array(result.grid_values)
    fig, ax = plt.subplots(figsize=(COLUMN * 1.15, COLUMN))
    im = ax.pcolormesh(b, a, np.log10(np.minimum(z, PENALTY)), shading="nearest", cmap="viridis")
    fig.colorbar(im, ax=ax, label="log10 objective")
    ax.plot(result.best[result.names[1]], result.best[result.names[0]], "r*", ms=10, label="best")
    ax.plot(result.start[result.names[1]], result.start[result.names[0]], "wo", ms=4, label="grid best")
    ax.set_xlabel(result.names[1])
    ax.set_ylabel(result.names[0])
    ax.set_title(title)
    ax.legend(loc="upper right")
    ax.grid(False)
    return save_figure(fig, path)


def _ready_references() -> list[str]:
    """The registered references whose default parameters are complete (step, square)."""
    out = []
    for n in references.names():
        try:
            references.default_params(n)
        except ConfigError:
            continue
        out.append(n)
    return out


def main(argv: list[str] | None = None, prog: str = "python -m cddr_mj.tune") -> int:

    if argv is None:
        install()
        flags.tolerant_stdout()
    argv = list(sys.argv[1:] if argv is None else argv)
    p = flags.Parser(prog=prog, description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter,
                   epilog="exit codes: 0 done, 2 bad input, 130 interrupted")
    p.add_argument("scenario", choices=_ready_references(), help="a reference that runs with its default parameters")
    p.add_argument("--controller", required=True, help=f"{', '.join(controllers.names())} or path/to/file.py:ClassName")
    p.add_argument("--plant", default=ideal_plant(), help=f"{', '.join(plants.names())} or your plant class")
    p.add_argument("--robot", default=None, metavar="NAME|FILE.toml",
                   help="the robot: a library name (models/robots) or a robot file (default: the robust spec's, "
                        "else cddr4)")
    p.add_argument("--gains", default=None, help="comma-separated gains to search (first two are gridded)")
    p.add_argument("--grid", type=flags.integer, default=5, help="grid points per gridded gain")
    p.add_argument("--max-evals", type=flags.integer, default=40, help="runs allowed to the Powell search")
    p.add_argument("--duration", type=flags.finite_float("--duration"), default=ScenarioConfig().duration)
    p.add_argument("--ts", type=flags.finite_float("--ts"), default=0.1)
    p.add_argument("--workers", type=flags.integer, default=None, help="processes (default: all cores)")
    p.add_argument("--robust", default=None, metavar="STUDY",
                   help="minimise a statistic of ISE over this study's uncertainty set (robustness, or a spec file)")
    p.add_argument("--samples", type=flags.integer, default=16, help="--robust: samples of the uncertainty set")
    p.add_argument("--statistic", choices=["mean", "p95"], default="mean", help="--robust: what to minimise")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS", help="--robust: evaluate on this Dask scheduler "
                   "(default: a local Dask cluster of --workers)")
    p.add_argument("--timeout", type=flags.finite_float("--timeout"), default=10.0,
                   help="--robust: seconds to reach --scheduler")
    p.add_argument("--quiet", action="store_true", help="no progress lines (the result line stays)")
    p.add_argument("--out", type=flags.out_dir, default=Path("runs"))
    try:
        a = p.parse_args(flags.join_negative_values(argv, p))
    except SystemExit as exc:
        return int(exc.code or 0)
    except ConfigError as exc:
        flags.print_error(prog, "error", str(exc))
        return 2
    try:

        if a.grid < 2 or a.max_evals < 0:
            raise ConfigError("--grid must be >= 2 and --max-evals >= 0")
        if a.workers is not None and a.workers < 1:
            raise ConfigError("--workers must be >= 1")
        name = controllers.resolve(a.controller)
        # the one builder: a robot file's reference defaults come with it
        cfg = api_config(a.scenario, robot=a.robot or DEFAULT_ROBOT, duration=a.duration, ts=a.ts, controllers=(a.controller,),
                         plants=(a.plant,), video=False, figures=False)
        names = tuple(n.strip() for n in a.gains.split(",")) if a.gains else None
        bounds = controllers.tunable(name)
        for n in names or ():
            if n not in bounds:
                raise ConfigError(f"{name} has no tunable gain {n!r}; choose from {','.join(bounds) or 'none'}")
        if not bounds:
            raise ConfigError(f"{name} declares no tunable gains (a class attribute tunable = {{gain: (low, high)}})")

        validate(cfg)
        robust = None
        if a.robust:

            if a.samples < 1:
                raise ConfigError("--samples must be >= 1")
            d = study.load_spec(a.robust)
            d.update(samples=a.samples, duration=a.duration)
            if a.robot is not None:
                d["robot"] = a.robot
            robust = study.parse_spec(d)
            if a.timeout <= 0:
                raise ConfigError(f"--timeout must be > 0, got {a.timeout:g}")
            # before anything is written: an unreachable scheduler is bad input
            client, cluster = study.dask_client(a.workers, a.scheduler, a.timeout)
        rd = RunDir(a.out, f"tune-{a.scenario}-{name}-{utc_stamp()}")
    except (ConfigError, OSError) as exc:
        flags.print_error(prog, "error", str(exc))
        return 2
    except (KeyboardInterrupt, Interrupted) as exc:
        flags.print_error(prog, "interrupted", "nothing was written")
        return getattr(exc, "code", 130)
    total = a.grid ** min(2, len(names or bounds)) + a.max_evals

    def progress(k: int, best: float) -> None:
        if not a.quiet:
            print(f"tune: evaluation {k} of at most {total}, best {best:.6g}", file=sys.stderr, flush=True)
    try:
        with surfaced():  # a signal, however wrapped, ends as interrupted
            if robust is None:
                with default_executor(a.workers) as ex:
                    res = tune(cfg, a.controller, a.plant, names, a.grid, a.max_evals, ex, progress=progress)
            else:
                names = tuple(names or bounds)
                obj = RobustObjective(robust.to_dict(), name, a.scenario, a.plant, names, a.statistic)
                try:  # Dask's concurrent.futures executor: the same optimiser, the runs on the cluster
                    res = minimise(obj, names, [bounds[n] for n in names], [getattr(cfg.params_of(name), n) for n in names],
                                   a.grid, a.max_evals, client.get_executor(), progress)
                finally:
                    client.close()
                    if cluster is not None:
                        cluster.close()
            rd.write_json("config.json", {"config": cfg.to_dict(), "gains": list(res.names), "grid": a.grid, "max_evals": a.max_evals,
                                          "robust": None if robust is None else {"spec": robust.to_dict(), "statistic": a.statistic}})
            rd.write_json("tuning.json", res.to_dict())
            landscape_figure(res, rd.file("landscape.png"), f"{name} on {a.plant}, {a.scenario}: ISE x + y")
            path = rd.complete()
    except (KeyboardInterrupt, Interrupted) as exc:
        rd.fail(exc)
        flags.print_error(prog, "interrupted", "the run directory is marked .failed")
        return getattr(exc, "code", 130)
    except BaseException as exc:
        rd.fail(exc)
        raise
    gains = ", ".join(f"{k} = {v:.4g}" for k, v in res.best.items())
    what = "ISE x + y" if robust is None else f"{a.statistic} ISE x + y over {robust.n_samples} samples of {robust.name}"
    flags.safe_print(f"best gains: {gains}; {what} = {res.best_value:.6g} after {res.evaluations} evaluations; wrote {path}")
    return 0
