"""One experiment: every chosen controller on every chosen plant, then the analysis, the
tables, the files, the figures and the video, in one complete run directory."""

from __future__ import annotations

import concurrent.futures as cf
import os
import platform
from importlib import metadata
import sys
import dataclasses
import zipfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from cddr_mj.core.version import __version__
from cddr_mj.analysis.metrics import compare_plants, metrics, unserved_warning
from cddr_mj.model.config import RunConfig
from cddr_mj.model.robot import copy_robot_file, pinned
from cddr_mj.model.record import DENSE_FIELDS, OPTIONAL_SAMPLE_FIELDS, SAMPLE_FIELDS, SHAPE_FIELDS, RunRecord, on_disk, record_on_disk
from cddr_mj.control.references import dense_path
from cddr_mj.outputs.tables import comparison_key, comparison_pairs, run_report
from cddr_mj.core.rundir import run_directory, utc_stamp, write_json
from cddr_mj.core.jobs import fork_context, run_jobs
from cddr_mj.core.spill import drop_pages, map_large_blocks, receiving, release
from cddr_mj.sim.simulation import simulate
from cddr_mj.control.controllers import make_controller
from cddr_mj.outputs.html import write_index
from cddr_mj.sim.plants import make_plant
from cddr_mj.outputs.plots import draw_record_free, figure, figure_jobs, record_free_figures
from cddr_mj.core.registry import commands_tensions, has_forces, is_ideal, references
from cddr_mj.analysis.inverse import inverse_dynamics
from cddr_mj.core.errors import ConfigError
from cddr_mj.outputs.rendering import DEBIAN_HINT, GLUnavailable, mujoco_gl_error, no_gl, set_no_gl
from cddr_mj.core.resources import check
from cddr_mj.outputs.video import gl_jobs, video_plant, close_composers, video_jobs, video_plans
from cddr_mj.core.signals import check as check_interrupt, child_init, terminate_pool
from cddr_mj.model.feasibility import check_robot_points
from cddr_mj.core.lazy import pandas as pd
from tqdm import tqdm


@dataclass(frozen=True)
class Results:
    """The records of a run, their metrics and the comparisons of each plant with the ideal one."""

    config: RunConfig
    records: dict[str, dict[str, RunRecord]]  # plant -> controller -> record
    metrics: dict[str, dict[str, dict]]  # plant -> controller -> indices
    comparisons: dict[tuple[str, str], dict[str, dict[str, float]]]  # (ideal, plant) -> controller -> deviation

    def __repr__(self) -> str:
        """One line: the scenario, robot, parts and each run's ISE (the records stay out of it)."""
        cfg = self.config
        ise = "; ".join(f"{p}/{c} {sum(m['ise'].values()):.4g}" for p, d in self.metrics.items() for c, m in d.items())
        return (f"Results({cfg.scenario.name}, robot {cfg.robot.name}, {cfg.scenario.duration:g} s, "
                f"{len(cfg.controller_names)} controllers x {len(cfg.plant_names)} plants; ISE {ise})")

    def metrics_json(self) -> dict:
        out = {"scenario": self.config.scenario.name, "runs": self.metrics}
        for (ideal, other), cmp in self.comparisons.items():
            out[comparison_key(ideal, other)] = cmp
        return out

    def report(self) -> str:
        return run_report(self.config.scenario.name, self.metrics, self.comparisons)

    def warnings(self) -> list[str]:
        """One line per run whose demanded wrench went unserved in more than
        metrics.UNSERVED_SHARE of its samples."""
        return [w for p, d in self.metrics.items() for c, m in d.items()
                if (w := unserved_warning(p, c, m)) is not None]

    def to_dataframe(self):
        """One row per (plant, controller, sample time): the sample arrays, long format."""

        return pd.concat([record_frame(r) for d in self.records.values() for r in d.values()], ignore_index=True)

    def metrics_frame(self):
        """One row per (plant, controller): every scalar index, per-axis ones as `<name>_x`, `<name>_y`."""

        rows = []
        for plant, d in self.metrics.items():
            for c, m in d.items():
                row = {"plant": plant, "controller": c}
                for k, v in m.items():
                    if isinstance(v, dict):
                        row.update({f"{k}_{a}": x for a, x in v.items()})
                    else:
                        row[k] = v
                rows.append(row)
        return pd.DataFrame(rows)

    def plot(self, kind: str = "xy"):
        """A matplotlib Figure (not saved): 'xy', 'time', 'error' or 'tensions'."""

        return figure(self, kind)

    def save(self, out: Path | str = "runs", name: str | None = None, quiet: bool = True, workers: int | None = None) -> Path:
        """Write a complete run directory (files, figures and video as configured) under `out`
        and return its path (quiet=False also prints it)."""
        path = save_results(self, Path(out), name=name, workers=workers)
        if not quiet:
            print(f"wrote {path}")
        return path


def record_frame(r: RunRecord):

    cols = {"plant": r.plant, "controller": r.controller, "t": r.t}
    for name in ("position", "reference", "reference_rate", "error", "integral", "command"):
        a = getattr(r, name)
        for j, c in enumerate(r.coords):
            cols[f"{name}_{c}"] = a[:, j]
    for i in range(r.rates_cmd.shape[1]):
        cols[f"rate_cmd_{i + 1}"] = r.rates_cmd[:, i]
    return pd.DataFrame(cols)


def versions() -> dict[str, str]:
    """The versions a run's numbers depend on, from the installed distributions (nothing
    is imported for it)."""
    return {
        "cddr_mj": __version__,
        "mujoco": metadata.version("mujoco"),
        "numpy": np.__version__,
        "scipy": metadata.version("scipy"),
        "scikit-fuzzy": metadata.version("scikit-fuzzy"),
        "python": platform.python_version(),
    }


_VALIDATED: list[RunConfig] = []  # the configs checked lately: the same object is not checked twice


def validate(cfg: RunConfig, out: Path | None = None) -> None:
    """Refuse, before anything runs, what the machine cannot hold (resources.check: memory,
    steps, and with `out` its disk), a reference that leaves the workspace, or, on a plant
    with forces and a tension distribution, the wrench-feasible workspace. A config object
    validated already passes at once (the CLI, execute and run_all each ask)."""
    if any(c is cfg for c in _VALIDATED):
        return
    check(cfg, out)
    _check(cfg)
    _VALIDATED.append(cfg)
    del _VALIDATED[:-8]


def _check(cfg: RunConfig) -> None:
    if any(commands_tensions(c) for c in cfg.controller_names):
        # a model-based controller: where its reference needs tensions no distribution gives
        res = inverse_dynamics(cfg)
        if res.intervals:
            raise ConfigError(f"the {cfg.scenario.name} reference is dynamically infeasible on robot "
                              f"{cfg.robot.geometry.name}: {res.describe()}; see python -m cddr_mj.dynamics")
    # every robot: its bounds, its anchors' margin, and where its cables can hold it (the band
    # this run's flags give, not the robot file's)
    taut = cfg.physics.taut and has_video_plant(cfg)
    check_robot_points(np.atleast_2d(cfg.scenario.start), cfg.physics, taut=taut, what="start")
    name = references.resolve(cfg.scenario.kind)
    what = getattr(references.get(name), "point_name", None) or f"{name} reference point"
    check_robot_points(dense_path(cfg), cfg.physics, taut=taut, what=what)


def _progress(total: int, desc: str, quiet: bool):
    if quiet or not sys.stderr.isatty():
        return None

    return tqdm(total=total, desc=desc, unit="sample", leave=False)


def _simulate_pair(args) -> RunRecord:
    cfg, ctrl, plant = args
    return simulate(cfg, ctrl, plant)


def _draw_record_free(args) -> None:
    cfg, key, out = args
    draw_record_free(cfg, key, out)


def run_order(cfg: RunConfig) -> list[tuple[str, str]]:
    """The (plant, controller) pairs in the order workers take them: the physical plants'
    runs first, the ideal ones' (cheaper: a kinematic run of the paper's robot costs a
    sixth of its physics run) after, so that the cores finish together. On two cores the
    paper's six runs took 14.5 s, a controller's two runs side by side; the order changes no
    number (each run is independent and deterministic)."""
    return sorted(((p, c) for p in cfg.plant_names for c in cfg.controller_names), key=lambda pc: is_ideal(pc[0]))


def analyse(cfg: RunConfig, records: dict[str, dict[str, RunRecord]]) -> Results:
    """The metrics of every run and the comparisons of the plants' runs, one record (or pair)
    at a time: the pages of records on disk that each one read are let go before the next
    (core.spill.drop_pages), so that this process's memory does not grow with the runs."""
    mets: dict = {p: {} for p in records}
    for p, d in records.items():
        for c, tr in d.items():
            mets[p][c] = metrics(tr)
            drop_pages()
    comparisons = {}
    for ideal, other in comparison_pairs(list(records)):
        comparisons[(ideal, other)] = {}
        for c in records[other]:
            comparisons[(ideal, other)][c] = compare_plants(records[ideal][c], records[other][c])
            drop_pages()
    return Results(cfg, records, mets, comparisons)


def warm_controllers(cfg: RunConfig) -> None:
    """The controllers' part of `warm` (it does not import MuJoCo)."""

    for c in cfg.controller_names:
        make_controller(c, cfg.controller_params[c])


def warm(cfg: RunConfig) -> None:
    """Build each part once in this process, so that forked workers inherit its imports and
    caches (scipy, MuJoCo, the fuzzy surface) instead of each loading them again. Nothing
    built here is kept: the runs build their own parts."""

    warm_controllers(cfg)
    for p in cfg.plant_names:
        make_plant(p, cfg.robot, cfg.timing.ts, 1, cfg.plant_params[p])


def run_all(cfg: RunConfig, quiet: bool = True, workers: int = 1, spill_to: Path | None = None,
            figures_to: Path | None = None) -> Results:
    """Every controller on every plant; with workers > 1 the runs go to forked processes
    (each run is independent and deterministic, so the numbers are the same). With
    `spill_to` (a folder), each record moves into an unlinked file there as soon as its run
    is done (model.record.record_on_disk): the process holds one run's arrays at a time.
    With `figures_to` (a folder), the figures that need no record (the workspace map, the
    controllers' own: `plots.record_free_figures`) are drawn there by the workers the runs
    leave free."""
    with pinned(cfg.robot.name):
        return _run_all(cfg, quiet, workers, spill_to, figures_to)


def _run_all(cfg: RunConfig, quiet: bool, workers: int, spill_to: Path | None = None,
             figures_to: Path | None = None) -> Results:
    def keep(rec: RunRecord) -> RunRecord:
        return rec if spill_to is None else record_on_disk(rec, spill_to)

    validate(cfg)
    ctrls, plants = cfg.controller_names, cfg.plant_names
    pairs = run_order(cfg)
    drawn = record_free_figures(cfg) if figures_to is not None else []
    ctx = fork_context()
    done: dict[tuple[str, str], RunRecord] = {}
    if workers > 1 and len(pairs) > 1 and ctx is not None:

        warm(cfg)
        map_large_blocks()  # fixed, not glibc's rising threshold, in this process and the workers forked below
        bar = _progress(len(pairs), "runs", quiet)
        ex = cf.ProcessPoolExecutor(max_workers=min(workers, len(pairs)), mp_context=ctx, initializer=child_init)
        try:
            futs = {ex.submit(_simulate_pair, (cfg, c, p)): (p, c) for p, c in pairs}  # the workers fork here
            figs = {ex.submit(_draw_record_free, (cfg, k, figures_to)) for k in drawn}
            waiting = set(futs) | figs
            with receiving():  # each record freed for good once on disk
                while waiting:  # short waits: the main thread sees a signal within 0.25 s (core.signals.check)
                    finished, waiting = cf.wait(waiting, timeout=0.25, return_when=cf.FIRST_COMPLETED)
                    check_interrupt()
                    for f in finished:  # the future lets go of its record (a copy stays on disk, with spill_to)
                        if f in figs:
                            f.result()
                            continue
                        done[futs.pop(f)] = keep(f.result())
                        if bar:
                            bar.update(1)
        except BaseException:
            terminate_pool(ex)
            raise
        else:
            ex.shutdown()
        finally:
            if bar:
                bar.close()
    else:
        for plant, ctrl in pairs:
            bar = _progress(cfg.n_samples, f"{ctrl} on {plant}", quiet)
            try:
                done[(plant, ctrl)] = keep(simulate(cfg, ctrl, plant, bar.update if bar else None))
            finally:
                if bar:
                    bar.close()
        for k in drawn:
            draw_record_free(cfg, k, figures_to)
    return analyse(cfg, {p: {c: done[(p, c)] for c in ctrls} for p in plants})


def trajectory_arrays(results: Results, every: int) -> dict[str, np.ndarray]:
    """Flat arrays for trajectories.npz: '<plant>__<controller>__<field>'. Sample arrays
    are complete; dense arrays keep every `every`-th physics step."""
    out = {}
    for plant, d in results.records.items():
        for ctrl, tr in d.items():
            pre = f"{plant}__{ctrl}__"
            for name in SAMPLE_FIELDS:
                out[pre + name] = getattr(tr, name)
            for name in (*OPTIONAL_SAMPLE_FIELDS, *SHAPE_FIELDS):  # setpoints, measured positions, cable shapes
                if getattr(tr, name) is not None:
                    out[pre + name] = getattr(tr, name)
            for name in DENSE_FIELDS:
                a = getattr(tr, name)
                if a is not None:
                    out[pre + name] = a[::every]
    return out


def write_results(results: Results, out: Path) -> None:
    """metrics.json, report.md and trajectories.npz into the directory `out`."""
    write_json(out / "metrics.json", results.metrics_json())
    (out / "report.md").write_text(results.report())
    _savez(out / "trajectories.npz", trajectory_arrays(results, results.config.output.dense_every))


def _savez(path: Path, arrays: dict[str, np.ndarray]) -> None:
    """np.savez(path, **arrays) as numpy writes it (an uncompressed zip64 entry `<key>.npy`
    each), with the pages of records on disk each array read let go before the next
    (core.spill.drop_pages): writing a run's arrays does not hold them all at once."""
    with zipfile.ZipFile(path, mode="w", compression=zipfile.ZIP_STORED, allowZip64=True) as zf:
        for key, val in arrays.items():
            with zf.open(key + ".npy", "w", force_zip64=True) as fid:
                np.lib.format.write_array(fid, np.asanyarray(val), allow_pickle=True)
            drop_pages()


def has_video_plant(cfg: RunConfig) -> bool:
    """Whether a chosen plant has forces, so that the video (which needs GL) will be made."""

    return any(has_forces(p) for p in cfg.plant_names)


def has_video(results: Results) -> bool:

    return results.config.output.video.enabled and video_plant(results) is not None


def check_video_gl(cfg: RunConfig) -> None:
    """Before a video (the API's path; the CLI chose its backend up front): if MuJoCo could not
    load its GL library, the raster video is drawn by the 2-D path alone, and
    --video-renderer mujoco is refused in one line."""
    if no_gl():
        return
    err = mujoco_gl_error()
    if err is not None:
        video_without_gl(cfg, f"MuJoCo cannot load GL ({err}); {DEBIAN_HINT}")


def video_without_gl(cfg: RunConfig, reason: str) -> None:
    """No GL (`reason` says why): every robot's raster video is drawn by the 2-D path alone
    from now on in this process and its workers; --video-renderer mujoco needs MuJoCo's
    renderer and is refused in one line."""
    if cfg.output.video.renderer != "raster":
        raise GLUnavailable(f"the video of --video-renderer {cfg.output.video.renderer} is drawn by MuJoCo's renderer, "
                            f"and {reason}")
    set_no_gl(reason)


def write_outputs(results: Results, path: Path, workers: int = 1, record_free: bool = True) -> None:
    """Files, figures and video of `results` into the existing directory `path`. The
    video's chunks (each rendered and encoded by a worker with its own GL context, then
    joined without re-encoding) and the figures are jobs that `workers` processes share;
    `record_free=False`: the figures that need no record are there already (run_all's
    `figures_to`)."""

    write_results(results, path)
    video, plans, finish = [], [], []
    figures = figure_jobs(results, path, record_free) if results.config.output.figures else []
    if has_video(results):
        check_video_gl(results.config)
        plans = video_plans(results, path, workers)
        video = [j for p in plans for j in video_jobs(results, p, workers)]
        finish.append(close_composers)

    if workers > 1:
        release()  # what the forked workers would copy the page tables of: freed memory handed back first
    run_jobs(**gl_jobs(video, figures), workers=workers, finish=finish, what="writing the video or the figures")
    for p in plans:
        p.finish()

    write_index(path)


def config_record(cfg: RunConfig) -> dict:
    """config.json: the config (None in the physics plant's Params: the robot's value), those
    values as this robot resolved them, and the versions the numbers depend on."""
    resolved = {f.name: getattr(cfg.physics, f.name) for f in dataclasses.fields(cfg.physics) if f.name != "robot"
                and not (f.name == "cable_per" and not cfg.physics.cable_per)}  # per-cable data only where given
    # the physics step the run used (substeps 0 in the config: the resolving count, chosen here)
    resolved["substeps"] = cfg.physics.physics_substeps
    resolved["physics_step"] = cfg.physics.physics_step
    # the registered name of each part as given (a plug-in's spec -> its `name`): a reader that
    # does not import the plug-ins still knows which records are whose
    names = {"controllers": list(cfg.controller_names), "plants": list(cfg.plant_names),
             "reference": references.resolve(cfg.scenario.kind)}
    return {"config": cfg.to_dict(), "physics_resolved": resolved, "versions": versions(), "names": names}


def write_config(cfg: RunConfig, path: Path) -> None:
    """config.json and the robot file's copy (robot/NAME.toml): the directory needs nothing
    outside it to be read again."""
    rec = config_record(cfg)
    rec["robot_file"] = copy_robot_file(cfg.robot.name, path)
    write_json(path / "config.json", rec)


def save_results(results: Results, out: Path, name: str | None = None, workers: int | None = None) -> Path:
    workers = workers if workers is not None else (os.cpu_count() or 1)
    with pinned(results.config.robot.name), run_directory(out, name or f"{results.config.scenario.name}-{utc_stamp()}") as rd:
        write_config(results.config, rd.path)
        write_outputs(results, rd.path, workers)
    return rd.final


def execute(cfg: RunConfig, out: Path, quiet: bool = True, name: str | None = None,
            workers: int | None = None) -> tuple[Path, Results]:
    """Run, analyse and write everything into a new run directory; returns its path.
    On failure the directory is renamed `<name>.failed/` and the exception re-raised."""
    validate(cfg)
    workers = workers if workers is not None else (os.cpu_count() or 1)
    with pinned(cfg.robot.name), run_directory(out, name or f"{cfg.scenario.name}-{utc_stamp()}") as rd:
        write_config(cfg, rd.path)
        # each record into an unlinked file of the run directory as its run ends (core.spill),
        # and after the analysis the errors it cached: the figures' and the video's forked
        # workers do not copy them as their own memory
        # the figures that need no record (workspace map, the controllers' own): drawn by the workers the runs leave free
        early = rd.path if cfg.output.figures else None
        results = run_all(cfg, quiet, workers=workers, spill_to=rd.path, figures_to=early)
        results = dataclasses.replace(results, records=on_disk(results.records, rd.path))
        write_outputs(results, rd.path, workers, record_free=early is None)
    return rd.final, results
