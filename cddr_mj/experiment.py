"""One experiment: every chosen controller on every chosen plant, then the analysis, the
tables, the files, the figures and the video, in one complete run directory."""

from __future__ import annotations

import platform
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from . import __version__
from .analysis import compare_plants, metrics
from .config import RunConfig
from .report import run_report
from .rundir import RunDir, utc_stamp, write_json
from .simulation import Trajectory, n_samples, simulate
from .trajectories import check_scenario


@dataclass(frozen=True)
class Results:
    config: RunConfig
    trajectories: dict[str, dict[str, Trajectory]]  # plant -> controller -> record
    metrics: dict[str, dict[str, dict]]  # plant -> controller -> indices
    comparison: dict[str, dict[str, float]]  # controller -> kinematic-vs-physics deviation

    def metrics_json(self) -> dict:
        out = {"scenario": self.config.scenario.kind, "runs": self.metrics}
        if self.comparison:
            out["kinematic_vs_physics"] = self.comparison
        return out

    def report(self) -> str:
        return run_report(self.config.scenario.kind, self.metrics, self.comparison)


def versions() -> dict[str, str]:
    import mujoco
    import scipy
    import skfuzzy

    return {
        "cddr_mj": __version__,
        "mujoco": mujoco.__version__,
        "numpy": np.__version__,
        "scipy": scipy.__version__,
        "scikit-fuzzy": skfuzzy.__version__,
        "python": platform.python_version(),
    }


def validate(cfg: RunConfig) -> None:
    """Refuse, before anything runs, a scenario that leaves the workspace."""
    check_scenario(cfg.scenario, cfg.robot.anchors, cfg.robot.anchor_margin)


def _progress(total: int, desc: str, quiet: bool):
    if quiet or not sys.stderr.isatty():
        return None
    from tqdm import tqdm

    return tqdm(total=total, desc=desc, unit="sample", leave=False)


def _simulate_pair(args) -> Trajectory:
    cfg, ctrl, plant = args
    return simulate(cfg, ctrl, plant)


def _fork_context():
    import multiprocessing as mp

    return mp.get_context("fork") if "fork" in mp.get_all_start_methods() else None


def run_all(cfg: RunConfig, quiet: bool = True, workers: int = 1) -> Results:
    """Every controller on every plant; with workers > 1 the runs go to forked processes
    (each run is independent and deterministic, so the numbers are the same)."""
    validate(cfg)
    pairs = [(plant, ctrl) for plant in cfg.plants for ctrl in cfg.controllers]
    ctx = _fork_context()
    done: dict[tuple[str, str], Trajectory] = {}
    if workers > 1 and len(pairs) > 1 and ctx is not None:
        import concurrent.futures as cf

        bar = _progress(len(pairs), "runs", quiet)
        with cf.ProcessPoolExecutor(max_workers=min(workers, len(pairs)), mp_context=ctx) as ex:
            futs = {ex.submit(_simulate_pair, (cfg, c, p)): (p, c) for p, c in pairs}
            for f in cf.as_completed(futs):
                done[futs[f]] = f.result()
                if bar:
                    bar.update(1)
        if bar:
            bar.close()
    else:
        for plant, ctrl in pairs:
            bar = _progress(n_samples(cfg), f"{ctrl} on {plant}", quiet)
            try:
                done[(plant, ctrl)] = simulate(cfg, ctrl, plant, bar.update if bar else None)
            finally:
                if bar:
                    bar.close()
    trajs = {p: {c: done[(p, c)] for c in cfg.controllers} for p in cfg.plants}
    mets = {p: {c: metrics(tr, cfg.scenario) for c, tr in d.items()} for p, d in trajs.items()}
    comparison = {}
    if "kinematic" in trajs and "physics" in trajs:
        comparison = {c: compare_plants(trajs["kinematic"][c], trajs["physics"][c]) for c in cfg.controllers}
    return Results(cfg, trajs, mets, comparison)


def trajectory_arrays(results: Results, every: int) -> dict[str, np.ndarray]:
    """Flat arrays for trajectories.npz: '<plant>__<controller>__<field>'. Sample arrays
    are complete; dense arrays keep every `every`-th physics step."""
    out = {}
    for plant, d in results.trajectories.items():
        for ctrl, tr in d.items():
            pre = f"{plant}__{ctrl}__"
            for name in ("t", "position", "reference", "error", "integral", "command", "rates_cmd"):
                out[pre + name] = getattr(tr, name)
            for name in ("t_dense", "position_dense", "reference_dense", "lengths_dense", "rates_dense"):
                out[pre + name] = getattr(tr, name)[::every]
            if tr.tension_dense is not None:
                out[pre + "tension_dense"] = tr.tension_dense[::every]
    return out


def write_results(results: Results, out: Path) -> None:
    """metrics.json, report.md and trajectories.npz into the directory `out`."""
    write_json(out / "metrics.json", results.metrics_json())
    (out / "report.md").write_text(results.report())
    np.savez(out / "trajectories.npz", **trajectory_arrays(results, results.config.dense_every))


def _figures_child(results: Results, path: Path) -> None:
    from .plots import write_figures

    write_figures(results, path)


def execute(cfg: RunConfig, out: Path, quiet: bool = True, name: str | None = None,
            workers: int | None = None) -> tuple[Path, Results]:
    """Run, analyse and write everything into a new run directory; returns its path.
    On failure the directory is renamed `<name>.failed/` and the exception re-raised."""
    import os

    validate(cfg)
    workers = workers if workers is not None else (os.cpu_count() or 1)
    rd = RunDir(out, name or f"{cfg.scenario.kind}-{utc_stamp()}")
    try:
        rd.write_json("config.json", {"config": cfg.to_dict(), "versions": versions()})
        results = run_all(cfg, quiet, workers=workers)
        write_results(results, rd.path)
        video = cfg.video.enabled and "physics" in results.trajectories
        ctx = _fork_context()
        child = None
        if cfg.figures and video and ctx is not None and workers > 1:
            # figures in a forked child while this process renders (no GL in the child)
            child = ctx.Process(target=_figures_child, args=(results, rd.path))
            child.start()
        elif cfg.figures:
            from .plots import write_figures

            write_figures(results, rd.path)
        try:
            if video:
                from .video import write_videos

                write_videos(results, rd.path, quiet=quiet)
        finally:
            if child is not None:
                child.join()
        if child is not None and child.exitcode != 0:
            raise RuntimeError(f"writing the figures failed (exit code {child.exitcode}); see the messages above")
        return rd.complete(), results
    except BaseException as exc:
        rd.fail(exc)
        raise
