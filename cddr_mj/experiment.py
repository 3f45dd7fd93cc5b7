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
from .rundir import RunDir, utc_stamp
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


def run_all(cfg: RunConfig, quiet: bool = True) -> Results:
    validate(cfg)
    trajs: dict[str, dict[str, Trajectory]] = {}
    for plant in cfg.plants:
        trajs[plant] = {}
        for ctrl in cfg.controllers:
            bar = _progress(n_samples(cfg), f"{ctrl} on {plant}", quiet)
            try:
                trajs[plant][ctrl] = simulate(cfg, ctrl, plant, bar.update if bar else None)
            finally:
                if bar:
                    bar.close()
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


def write_results(results: Results, rd: RunDir) -> None:
    rd.write_json("metrics.json", results.metrics_json())
    rd.write_text("report.md", results.report())
    rd.write_npz("trajectories.npz", trajectory_arrays(results, results.config.dense_every))


def execute(cfg: RunConfig, out: Path, quiet: bool = True, name: str | None = None, extra=None) -> tuple[Path, Results]:
    """Run, analyse and write everything into a new run directory; returns its path.
    On failure the directory is renamed `<name>.failed/` and the exception re-raised.
    `extra(results, rundir)` may add files (the paper report does)."""
    validate(cfg)
    rd = RunDir(out, name or f"{cfg.scenario.kind}-{utc_stamp()}")
    try:
        rd.write_json("config.json", {"config": cfg.to_dict(), "versions": versions()})
        results = run_all(cfg, quiet)
        write_results(results, rd)
        if cfg.figures:
            from .plots import write_figures

            write_figures(results, rd.path)
        if cfg.video.enabled and "physics" in results.trajectories:
            from .video import write_videos

            write_videos(results, rd.path, quiet=quiet)
        if extra is not None:
            extra(results, rd)
        return rd.complete(), results
    except BaseException as exc:
        rd.fail(exc)
        raise
