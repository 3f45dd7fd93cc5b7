"""Studies at scale: parameter grids and Monte Carlo uncertainty over any config field,
run on Dask, one Parquet row per (sample, scenario, controller, plant).

    python -m cddr_mj.study robustness --samples 200            (the built-in study)
    python -m cddr_mj.study SPEC.toml|SPEC.json [--samples N] [--seed S] [--out DIR]
    python -m cddr_mj.study --resume runs/study-robustness-...  (redo only what is missing)
        [--workers W | --scheduler ADDRESS] [--batch B] [--grid FIELD=V1,V2,...]
    python -m cddr_mj.study rerun STUDY_DIR ROW [--out DIR] [--no-video]
                                 (one row as an ordinary run directory, its ISE the row's, bitwise)

A spec names `scenarios`, `controllers`, `plants`, `duration`, `base` (fixed fields), `grid`
({field: [values]}: every combination) and `uncertain` ({field: {dist, ...}}: sampled per
sample). Fields are dotted config names: `robot.mass`, `robot.kv`, `robot.pretension`,
`scenario.sensor_noise`, `scenario.delay` (whole samples), `controller.<name>.<param>`, and
two derived uncertainties: `robot.anchor_error` (each anchor coordinate's error, m, drawn
from the distribution coordinate by coordinate, unknown to the controller) and
`push.force` (a push of that many N in a random direction at the middle of the run for
0.2 s). Distributions: uniform (low, high), normal (std, mean 0 unless given), lognormal
(mean = the median, sigma of the log), the last two with optional low/high bounds that
clip; any other parameter is refused. A row's numbers depend only on (spec, seed,
sample): each sample draws from its own generator seeded by (seed, sample).
"""

from __future__ import annotations

import logging
import dataclasses as dc
import argparse
import dataclasses
import hashlib
import json
import os
import sys
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from cddr_mj.model.config import PHYSICS_FIELDS, PhysicsParams, DEFAULT_CONTROLLERS, DEFAULT_PLANTS, DEFAULT_SCENARIO, RunConfig
from cddr_mj.core.documents import read_document
from cddr_mj.core.errors import ConfigError

PROG = "python -m cddr_mj.study"
DISTS = ("uniform", "normal", "lognormal")
# each distribution's parameters: (required, accepted)
DIST_PARAMS = {"uniform": (("low", "high"), ("low", "high")),
               "normal": (("std",), ("mean", "std", "low", "high")),
               "lognormal": (("mean", "sigma"), ("mean", "sigma", "low", "high"))}
METRIC_COLUMNS = ("ise_x", "ise_y", "ise", "iae_x", "iae_y", "max_deviation", "final_error", "rate_cmd_rms",
                  "tension_min", "tension_max", "slack_fraction", "push_peak_deviation", "push_recovery_time_s")

from cddr_mj.core.paperdata import ROBUSTNESS  # noqa: E402  the built-in study: the paper's robustness claim
from cddr_mj.analysis.metrics import metrics, position_deviation
from cddr_mj.pipeline.experiment import execute as run_execute, validate
from cddr_mj.core.figstyle import PAGE, pyplot, save_figure
from cddr_mj.core.registry import controllers, has_forces, plants
from cddr_mj.outputs.tables import markdown_table, poles_findings, poles_markdown
from cddr_mj.model.robot import copy_robot_file, load_robot, robot_of_copy
from cddr_mj.core.rundir import check_writable, failure_dir, utc_stamp
from cddr_mj.core.signals import Interrupted, install
from cddr_mj.sim.simulation import SimulationError, simulate_many
from cddr_mj.pipeline import api
from cddr_mj.core import flags
from cddr_mj.outputs.html import write_index
from cddr_mj.analysis.linear import poles_table
from cddr_mj.core.lazy import pandas as pd
from cddr_mj.core.lazy import parquet as pq
from tqdm import tqdm
from cddr_mj.core.lazy import stats

BUILTIN = {"robustness": ROBUSTNESS}


@dataclass(frozen=True)
class Spec:
    name: str
    scenarios: tuple[str, ...]
    controllers: tuple[str, ...]
    plants: tuple[str, ...]
    duration: float | None
    samples: int
    seed: int
    base: dict = field(default_factory=dict)
    robot: str = "cddr4"  # a library robot or a robot file (robot.load_robot)
    grid: dict = field(default_factory=dict)
    uncertain: dict = field(default_factory=dict)

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)

    @property
    def grid_points(self) -> list[dict]:
        keys = list(self.grid)
        pts = [{}]
        for k in keys:
            pts = [{**p, k: v} for p in pts for v in self.grid[k]]
        return pts

    @property
    def n_samples(self) -> int:
        """Samples: every grid point times `samples` Monte Carlo draws (1 draw without uncertainty)."""
        return len(self.grid_points) * (self.samples if self.uncertain else 1)


def _number(x, what):
    if isinstance(x, bool) or not isinstance(x, (int, float)) or not np.isfinite(x):
        raise ConfigError(f"{what} must be a finite number, got {x!r}")
    return float(x)


def parse_spec(d: dict, build: bool = True) -> Spec:
    """Validate a spec dictionary: field names, distributions, values — before anything runs
    (`build`: also every sample's config; a rerun builds only its row's)."""
    known = {"name", "scenarios", "controllers", "plants", "duration", "samples", "seed", "base", "grid", "uncertain",
             "robot"}
    if not isinstance(d, dict):
        raise ConfigError("a study spec is a table of keys (scenarios, controllers, ...)")
    bad = sorted(set(d) - known)
    if bad:
        raise ConfigError(f"study spec has no key {bad[0]!r}; it has {', '.join(sorted(known))}")
    for key in ("base", "grid", "uncertain"):
        if key in d and not isinstance(d[key], dict):
            raise ConfigError(f"study spec: {key} must be a table of fields, got {type(d[key]).__name__}")
    for key in ("scenarios", "controllers", "plants"):
        if key in d and (not isinstance(d[key], (list, tuple)) or not all(isinstance(v, str) for v in d[key])):
            raise ConfigError(f"study spec: {key} must be a list of names")
    for key in ("samples", "seed"):
        v = d.get(key, 0)
        if isinstance(v, bool) or not isinstance(v, int) or v < 0:
            raise ConfigError(f"--{key} must be a whole number >= 0, got {v!r}")
    for k, v in dict(d.get("grid", {})).items():
        if not isinstance(v, (list, tuple)):
            raise ConfigError(f"grid field {k!r} must be a list of values")
    for k, v in dict(d.get("uncertain", {})).items():
        if not isinstance(v, dict):
            raise ConfigError(f"uncertain field {k!r} must be a table (dist, and its parameters)")
    both = sorted(set(d.get("grid", {})) & set(d.get("uncertain", {})))
    if both:
        raise ConfigError(f"field {both[0]!r} is both on the grid and uncertain: the draws would overwrite the grid's "
                          "values; keep it in one")
    spec = Spec(
        name=str(d.get("name", "study")),
        scenarios=tuple(d.get("scenarios", (DEFAULT_SCENARIO,))),
        controllers=tuple(d.get("controllers", DEFAULT_CONTROLLERS)),
        plants=tuple(d.get("plants", DEFAULT_PLANTS)),
        duration=None if d.get("duration") is None else _number(d["duration"], "duration"),
        samples=int(d.get("samples", 1)),
        seed=int(d.get("seed", 0)),
        base=dict(d.get("base", {})),
        robot=str(d.get("robot", "cddr4")),
        grid={k: list(v) for k, v in dict(d.get("grid", {})).items()},
        uncertain={k: dict(v) for k, v in dict(d.get("uncertain", {})).items()},
    )
    if spec.samples < 1:
        raise ConfigError(f"--samples must be >= 1, got {spec.samples}")
    if spec.n_samples > MAX_SAMPLES:
        raise ConfigError(f"the study has {spec.n_samples} samples (grid × --samples), more than the {MAX_SAMPLES} this "
                          "tool runs; lower --samples or the grid")
    for k, v in spec.grid.items():
        if not v:
            raise ConfigError(f"grid field {k!r} has no values")
    for k, u in spec.uncertain.items():
        dist = u.get("dist")
        if dist not in DISTS:
            raise ConfigError(f"uncertain field {k!r}: dist must be one of {', '.join(DISTS)}, got {dist!r}")
        need, takes = DIST_PARAMS[dist]
        for n in need:
            if n not in u:
                raise ConfigError(f"uncertain field {k!r}: a {dist} distribution needs {', '.join(need)}")
        extra = sorted(set(u) - {"dist", *takes})
        if extra:
            raise ConfigError(f"uncertain field {k!r}: a {dist} distribution takes {', '.join(takes)}, not {extra[0]!r}")
        for n, x in u.items():
            if n != "dist":
                _number(x, f"uncertain field {k!r} {n}")
        if "low" in u and "high" in u and not u["low"] <= u["high"]:
            raise ConfigError(f"uncertain field {k!r}: low ({u['low']:g}) must not exceed high ({u['high']:g})")
        for n in ("std", "sigma"):
            if n in u and u[n] < 0:
                raise ConfigError(f"uncertain field {k!r}: {n} must be >= 0, got {u[n]:g}")
        if dist == "lognormal" and u["mean"] <= 0:
            raise ConfigError(f"uncertain field {k!r}: a lognormal's mean (its median) must be > 0, got {u['mean']:g}")
    if not spec.scenarios or not spec.controllers or not spec.plants:
        empty = next(k for k in ("scenarios", "controllers", "plants") if not getattr(spec, k))
        raise ConfigError(f"study spec: {empty} is empty; name at least one")
    if not build:
        return spec
    # every field must name something real and every sample must be a valid config: build
    # them all before anything runs (cheap: no simulation)
    for scenario in spec.scenarios:
        for i in range(spec.n_samples):
            try:
                sample_config(spec, scenario, i)
            except ConfigError as exc:
                raise ConfigError(f"{exc}" if str(exc).startswith(("unknown field", "sample")) else
                                  f"sample {i} ({scenario}): {exc}") from None
    return spec


def draw(u: dict, rng: np.random.Generator, size=None):
    dist = u["dist"]
    if dist == "uniform":
        x = rng.uniform(u["low"], u["high"], size)
    elif dist == "normal":
        x = rng.normal(u.get("mean", 0.0), u["std"], size)
    else:
        x = u["mean"] * np.exp(rng.normal(0.0, u["sigma"], size))
    if "low" in u and dist != "uniform":
        x = np.maximum(x, u["low"])
    if "high" in u and dist != "uniform":
        x = np.minimum(x, u["high"])
    return x


def sample_values(spec: Spec, sample: int) -> dict[str, Any]:
    """The field values of one sample: its grid point, then its own draws."""
    pts = spec.grid_points
    per = spec.samples if spec.uncertain else 1
    values = dict(pts[sample // per])
    rng = np.random.default_rng([spec.seed, sample])
    for k in sorted(spec.uncertain):  # sorted: the draw order is part of the spec, not of dict order
        u = spec.uncertain[k]
        if k == "robot.anchor_error":  # every coordinate of every anchor (the paper's robot: 4 x 2)
            values[k] = [float(v) for v in draw(u, rng, _anchor_coords(spec.robot))]
        elif k == "push.force":
            values[k] = float(draw(u, rng))
            values["push.angle"] = float(rng.uniform(0.0, 2 * np.pi))
        else:
            values[k] = float(draw(u, rng))
    return values


def _anchor_coords(robot: str) -> int:

    geo = load_robot(robot)
    return geo.n * (2 if geo.planar else 3)


def _set(cfg_dict: dict, dotted: str, value) -> None:
    parts = dotted.split(".")
    if parts[0] == "robot" and len(parts) == 2 and parts[1] in PHYSICS_FIELDS:
        # robot.kv, robot.pretension, ...: the physics plant's parameters (version 0.3.0 kept them in robot)
        owner = [n for n in cfg_dict["plant_params"] if plants.params_class(n) is PhysicsParams]
        if not owner:
            raise ConfigError(f"{dotted} is a parameter of the physics plant, which this study does not run "
                              f"(plants: {', '.join(cfg_dict['plant_params'])})")
        parts = ["plant_params", owner[0], parts[1]]
    if parts[0] == "controller" and len(parts) == 3:
        parts = ["controller_params", parts[1], parts[2]]
    elif parts[0] == "plant" and len(parts) == 3:
        parts = ["plant_params", parts[1], parts[2]]
    d = cfg_dict
    for p in parts[:-1]:
        if not isinstance(d, dict) or p not in d or d[p] is None:
            raise ConfigError(f"unknown field {dotted!r}: no {p!r} (fields are robot.*, scenario.*, timing.*, "
                              "controller.<name>.<param>, plant.<name>.<param>)")
        d = d[p]
    if not isinstance(d, dict) or parts[-1] not in d:
        raise ConfigError(f"unknown field {dotted!r}: {'.'.join(parts[:-1]) or 'config'} has no {parts[-1]!r}")
    d[parts[-1]] = value


def sample_config(spec: Spec, scenario: str, sample: int):
    """The RunConfig of one (sample, scenario): every controller and plant of the spec."""

    kw = {"controllers": spec.controllers, "plants": spec.plants, "enabled": False, "figures": False,
          "robot": spec.robot}
    for key in ("plant.physics.winch", "robot.winch"):  # the winch kind decides which controllers a config takes
        if key in spec.base:
            kw["winch"] = spec.base[key]
    if spec.duration is not None:
        kw["duration"] = spec.duration
    base = api.config(scenario, **kw).to_dict()
    values = {**spec.base, **sample_values(spec, sample)}
    base["scenario"]["seed"] = int(np.random.default_rng([spec.seed, sample, 1]).integers(2**31))  # noise per sample
    for k, v in values.items():
        if k == "robot.anchor_error":
            dim = len(base["robot"]["anchors"][0])
            base["robot"]["anchor_offsets"] = [list(v[dim * i: dim * (i + 1)]) for i in range(len(v) // dim)]
        elif k == "push.force":
            dur = base["scenario"]["duration"]
            a = values["push.angle"]
            base["scenario"]["disturbances"] = [[dur / 2, 0.2, v * np.cos(a), v * np.sin(a)]]
        elif k == "push.angle":
            continue
        elif k == "scenario.seed":
            continue
        elif k == "scenario.delay":
            _set(base, k, int(v))
        else:
            _set(base, k, v)
    try:
        return RunConfig.from_dict(base)
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"sample {sample}: {exc}") from None


MAX_SAMPLES = 100_000  # a study beyond this is surely a typo (it would validate for minutes)
TRANSIENT_S = 10.0  # s: max deviation and min tension are taken after the initial transient


def row_metrics(m: dict, r=None) -> dict:
    """A row's indices. max_deviation: the largest |P − Pd| after TRANSIENT_S (the initial
    error of the step is the same for every controller); tension_min likewise (NaN: no forces)."""
    ise = m["ise"]
    pos = [a for a in ("x", "y", "z") if a in ise]  # the position coordinates (ISE sums them, m²·s)
    out = {"ise_x": ise["x"], "ise_y": ise["y"], "ise": sum(ise[a] for a in pos), "iae_x": m["iae"]["x"],
           "iae_y": m["iae"]["y"],
           "final_error": float(np.hypot(m["final_error"]["x"], m["final_error"]["y"]) if len(pos) == 2 else
                                np.linalg.norm([m["final_error"][a] for a in pos])),
           "rate_cmd_rms": m["rate_cmd_rms"]}
    out.update({f"ise_{a}": v for a, v in ise.items() if a not in ("x", "y")})  # other robots' further coordinates
    late = r.t_dense > min(TRANSIENT_S, 0.5 * r.t_dense[-1]) if r is not None else None
    if r is not None:

        out["max_deviation"] = float(position_deviation(r.error_dense[late], r.coords).max())
    else:
        out["max_deviation"] = float(np.linalg.norm([m["max_abs_error"][a] for a in pos]))
    out["tension_min"] = (float(r.tension_dense[late].min()) if r is not None and r.tension_dense is not None else np.nan)
    for k in ("tension_max", "slack_fraction"):
        out[k] = m.get(k, np.nan)
    pushes = m.get("pushes") or []
    out["push_peak_deviation"] = pushes[0]["peak_deviation"] if pushes and pushes[0]["peak_deviation"] is not None else np.nan
    out["push_recovery_time_s"] = (pushes[0]["recovery_time_s"] if pushes and pushes[0]["recovery_time_s"] is not None
                                   else np.nan)
    return out


def row_id(spec: Spec, sample: int, scenario: str, controller: str, plant: str) -> int:
    """A row's stable id: its place in (sample, scenario, controller, plant) order of the spec."""
    ns, nc, npl = len(spec.scenarios), len(spec.controllers), len(spec.plants)
    return ((sample * ns + spec.scenarios.index(scenario)) * nc + list(spec.controllers).index(controller)) * npl + \
        list(spec.plants).index(plant)


def row_of(spec: Spec, row: int) -> tuple[int, str, str, str]:
    """(sample, scenario, controller, plant) of a row id (the inverse of row_id)."""
    ns, nc, npl = len(spec.scenarios), len(spec.controllers), len(spec.plants)
    total = spec.n_samples * ns * nc * npl
    if not 0 <= row < total:
        raise ConfigError(f"row {row} is not in this study (rows 0..{total - 1})")
    row, p = divmod(row, npl)
    row, c = divmod(row, nc)
    sample, s = divmod(row, ns)
    return sample, spec.scenarios[s], spec.controllers[c], spec.plants[p]


def applied_values(cfg) -> dict:
    """What a row's run applied, every value (not the draws they came from): each anchor
    offset, the integer delay, the noise seed and std, the push's time, duration and force,
    mass and kv."""
    r, sc = cfg.physics, cfg.scenario
    out = {"applied.mass": r.mass, "applied.kv": r.kv, "applied.delay": int(sc.delay), "applied.seed": int(sc.seed),
           "applied.sensor_noise": float(sc.sensor_noise)}
    coords = "xyz"
    for i, off in enumerate(r.anchor_offsets or ()):
        for c, v in zip(coords, off):
            out[f"applied.anchor_{i + 1}_d{c}"] = float(v)
    for k, (t0, dur, fx, fy) in enumerate(sc.disturbances or ()):
        pre = "applied.push" if k == 0 else f"applied.push_{k + 1}"
        out.update({f"{pre}.t0": t0, f"{pre}.duration": dur, f"{pre}.fx": fx, f"{pre}.fy": fy})
    return out


def run_batch(spec_dict: dict, samples: list[int]) -> list[dict]:
    """Every (scenario, controller, plant) of the given samples: the rows (runs on a worker).
    The runs of one scenario, controller and plant go through one loop together
    (`simulation.simulate_many`; physics: one `mujoco.rollout` call per sample period)."""

    spec = parse_spec_light(spec_dict)
    rows: dict[tuple, dict] = {}
    for scenario in spec.scenarios:
        cfgs, flats, refused = {}, {}, {}
        for i in samples:
            vals = sample_values(spec, i)
            flats[i] = {("anchor_error_rms" if k == "robot.anchor_error" else k):
                        (float(np.sqrt(np.mean(np.square(v)))) if k == "robot.anchor_error" else v) for k, v in vals.items()}
            cfgs[i] = sample_config(spec, scenario, i)
            try:
                validate(cfgs[i])
            except ConfigError as exc:
                refused[i] = str(exc)
        c0 = cfgs[samples[0]]
        ok = [i for i in samples if i not in refused]
        for plant in c0.plant_names:
            for c in c0.controller_names:
                # every run of the batch through one loop (the physics plant: one rollout call a sample)
                done = dict(zip(ok, simulate_many([cfgs[i] for i in ok], c, plant)))
                for i in samples:
                    row = {"row": row_id(spec, i, scenario, c, plant), "sample": i, "scenario": scenario,
                           "controller": c, "plant": plant, **flats[i], **applied_values(cfgs[i])}
                    r = done.get(i)
                    if i in refused:
                        row.update({k: np.nan for k in METRIC_COLUMNS}, status="refused", message=refused[i])
                    elif isinstance(r, SimulationError):
                        row.update({k: np.nan for k in METRIC_COLUMNS}, status="failed", message=str(r))
                    else:
                        row.update(row_metrics(metrics(r), r), status="ok", message="")
                    rows[(i, scenario, c, plant)] = row
    return [rows[k] for k in sorted(rows)]


def parse_spec_light(d: dict) -> Spec:
    return Spec(**{**d, "scenarios": tuple(d["scenarios"]), "controllers": tuple(d["controllers"]),
                   "plants": tuple(d["plants"])})


def spec_hash(spec: Spec) -> str:
    return hashlib.sha256(json.dumps(spec.to_dict(), sort_keys=True).encode()).hexdigest()[:16]


def batches(spec: Spec, size: int) -> list[list[int]]:
    n = spec.n_samples
    return [list(range(s, min(n, s + size))) for s in range(0, n, size)]


def write_part(rows: list[dict], path: Path) -> None:
    """One batch's rows as a Parquet file, written whole or not at all."""

    tmp = path.with_name(f".{path.name}.tmp")
    pd.DataFrame(rows).to_parquet(tmp, index=False)
    os.replace(tmp, path)


def part_complete(path: Path, rows: int) -> bool:
    """Whether a rows part is a readable Parquet file of `rows` rows (its footer says)."""

    try:
        return pq.read_metadata(path).num_rows == rows
    except (OSError, ValueError):  # ArrowInvalid is a ValueError
        return False


def read_table(study_dir: Path):
    """The study's rows, sorted by (sample, scenario, controller, plant)."""

    parts = sorted((Path(study_dir) / "rows").glob("part-*.parquet"))
    if not parts:
        return pd.DataFrame()
    df = pd.concat([pd.read_parquet(p) for p in parts], ignore_index=True)
    return df.sort_values(["sample", "scenario", "controller", "plant"], kind="stable").reset_index(drop=True)


SCHEDULER_SCHEMES = ("tcp", "tls", "inproc", "ucx", "ws", "wss")  # Dask's comms


def check_scheduler_address(address: str) -> None:
    """Refuse, in one line, what cannot be a Dask scheduler's address: SCHEME://HOST:PORT with
    one of Dask's comm schemes, or HOST:PORT (tcp)."""
    scheme, sep, rest = address.partition("://")
    if not sep:
        scheme, rest = "tcp", address
    host, colon, port = rest.rpartition(":")
    ok = scheme in SCHEDULER_SCHEMES and (scheme == "inproc" or (colon and host and port.isdigit()
                                                                   and 0 < int(port) < 65536 and "/" not in host))
    if not ok:
        raise ConfigError(f"--scheduler {address!r} is not a Dask scheduler address: give tcp://HOST:PORT "
                          f"(schemes {', '.join(SCHEDULER_SCHEMES)}), e.g. tcp://127.0.0.1:8786")


def dask_client(workers: int | None, scheduler: str | None, timeout: float):
    """A Dask client: on `scheduler` (reached within `timeout` s, else one ConfigError line),
    or on a new LocalCluster of `workers` processes; (client, cluster or None)."""

    from dask.distributed import Client, LocalCluster

    for name in ("distributed", "distributed.scheduler", "distributed.nanny", "distributed.core", "distributed.worker",
                 "distributed.http.proxy"):
        logging.getLogger(name).setLevel(logging.ERROR)  # a study's progress is its bar, not Dask's log

    if scheduler:
        # Client's own timeout covers the connection, not the handshake: a server that accepts
        # and never answers held it forever (seen). The handshake runs in a daemon thread,
        # waited on for the same time.
        got: dict = {}

        def connect():
            try:
                got["client"] = Client(scheduler, timeout=timeout)
            except BaseException as exc:  # handed to the caller below
                got["error"] = exc

        th = threading.Thread(target=connect, name="dask-connect", daemon=True)
        th.start()
        th.join(timeout + 1.0)
        exc = got.get("error")
        if "client" in got:
            return got["client"], None
        if exc is not None and not isinstance(exc, (OSError, TimeoutError)):
            raise exc
        why = type(exc).__name__ if exc is not None else "no answer"
        raise ConfigError(f"cannot reach the Dask scheduler at {scheduler} within {timeout:g} s ({why}); "
                          "check --scheduler")
    # one thread per worker: the runs are single-threaded numpy/MuJoCo; the dashboard on a free port
    cluster = LocalCluster(n_workers=workers or os.cpu_count() or 1, threads_per_worker=1, processes=True,
                           dashboard_address=":0", scheduler_port=0, silence_logs=50)
    return Client(cluster), cluster


def execute(spec: Spec, study_dir: Path, workers: int | None = None, scheduler: str | None = None,
            batch: int = 4, quiet: bool = False, timeout: float = 10.0) -> Path:
    """Run the missing batches of `spec` into study_dir/rows/ (one Parquet file per batch)."""
    from dask.distributed import as_completed

    rows_dir = study_dir / "rows"
    rows_dir.mkdir(parents=True, exist_ok=True)
    all_batches = batches(spec, batch)
    n_rows = len(spec.scenarios) * len(spec.controllers) * len(spec.plants)

    def done(j: int, b: list[int]) -> bool:
        path = rows_dir / f"part-{j:05d}.parquet"
        if not path.exists():
            return False
        if part_complete(path, len(b) * n_rows):
            return True
        path.unlink()  # truncated, empty or not ours: redone
        if not quiet:
            print(f"study: {path.name} was damaged; it is redone", file=sys.stderr)
        return False

    todo = [(j, b) for j, b in enumerate(all_batches) if not done(j, b)]
    bar = None
    if not quiet:

        done_rows = (len(all_batches) - len(todo)) and sum(len(b) for j, b in enumerate(all_batches)
                                                           if (rows_dir / f"part-{j:05d}.parquet").exists()) * n_rows
        bar = tqdm(total=spec.n_samples * n_rows, initial=done_rows, unit="row", desc=f"study {spec.name}",
                   file=sys.stderr, dynamic_ncols=True)
    if not todo:
        return study_dir
    client, cluster = dask_client(workers, scheduler, timeout)
    try:
        spec_d = spec.to_dict()
        futures = {client.submit(run_batch, spec_d, b, key=f"cddr-{spec_hash(spec)}-{j}", pure=False, retries=2): j
                   for j, b in todo}
        for fut in as_completed(futures):
            j = futures[fut]
            rows = fut.result()
            write_part(rows, rows_dir / f"part-{j:05d}.parquet")
            if bar is not None:
                bar.update(len(rows))
    finally:
        if bar is not None:
            bar.close()
        client.close()
        if cluster is not None:
            cluster.close()
    return study_dir


# ---- the report ----

BOOTSTRAP = 1000  # resamples of the percentile bootstrap
LEVEL = 0.95


def bootstrap_ci(values, stat, seed=0, resamples: int = BOOTSTRAP, level: float = LEVEL) -> tuple[float, float]:
    """The percentile bootstrap interval of stat(values) (resampling the values with
    replacement, seeded: the same table gives the same interval)."""
    v = np.asarray(values, dtype=float)
    if len(v) < 2:
        return (np.nan, np.nan)
    rng = np.random.default_rng(seed)
    idx = rng.integers(0, len(v), (resamples, len(v)))
    boot = np.array([stat(v[i]) for i in idx])
    a = (1 - level) / 2
    return float(np.quantile(boot, a)), float(np.quantile(boot, 1 - a))


def summary(df):
    """mean / p5 / p50 / p95 of ISE, max deviation and min tension per (scenario, plant,
    controller), with bootstrap 95 % intervals of the ISE's p50 and p95."""
    ok = df[df["status"] == "ok"]
    out = []
    for k, ((sc, pl, c), g) in enumerate(ok.groupby(["scenario", "plant", "controller"], sort=True)):
        row = {"scenario": sc, "plant": pl, "controller": c, "runs": len(g)}
        for m in ("ise", "max_deviation", "tension_min"):
            v = g[m].dropna().to_numpy()
            for name, fn in (("mean", np.mean), ("p5", lambda a: np.percentile(a, 5)), ("p50", np.median),
                             ("p95", lambda a: np.percentile(a, 95))):
                row[f"{m}_{name}"] = float(fn(v)) if len(v) else np.nan
        v = g["ise"].dropna().to_numpy()
        for q in (50, 95):
            row[f"ise_p{q}_lo"], row[f"ise_p{q}_hi"] = bootstrap_ci(v, lambda a, q=q: np.percentile(a, q), seed=[k, q])
        out.append(row)

    return pd.DataFrame(out)


def rank_first(df):
    """P(each controller has the lowest ISE) per (scenario, plant), over the samples."""

    ok = df[df["status"] == "ok"]
    out = []
    for (sc, pl), g in ok.groupby(["scenario", "plant"], sort=True):
        wide = g.pivot_table(index="sample", columns="controller", values="ise")
        wide = wide.dropna()
        best = wide.idxmin(axis=1)
        for j, c in enumerate(wide.columns):
            first = (best == c).to_numpy(dtype=float)
            lo, hi = bootstrap_ci(first, np.mean, seed=[j, len(out)])
            out.append({"scenario": sc, "plant": pl, "controller": c, "p_first": float(np.mean(first)),
                        "p_first_lo": lo, "p_first_hi": hi, "samples": len(wide)})
    return pd.DataFrame(out)


def p95_finding(g, lab) -> str:
    """The lowest-p95 sentence of one (scenario, plant) group, stated only where the best
    controller's interval lies below every other's; otherwise how many samples would settle it
    (the intervals narrow as 1/√n)."""
    g = g.sort_values("ise_p95")
    best, rest = g.iloc[0], g.iloc[1:]
    head = f"{best.scenario}, {best.plant}: "
    if not len(rest):
        return head + f"only {lab(best.controller)} ran."
    runner = rest.iloc[0]
    if np.isfinite(best.ise_p95_hi) and all(best.ise_p95_hi < r.ise_p95_lo for r in rest.itertuples()):
        return (head + f"lowest p95 ISE {lab(best.controller)} ({best.ise_p95:.4g}, 95 % interval "
                f"[{best.ise_p95_lo:.4g}, {best.ise_p95_hi:.4g}]), below every other controller's interval.")
    gap = runner.ise_p95 - best.ise_p95
    width = (best.ise_p95_hi - best.ise_p95_lo) / 2 + (runner.ise_p95_hi - runner.ise_p95_lo) / 2
    if not (np.isfinite(width) and gap > 0):
        need = "more samples"
    else:
        need = f"about {int(np.ceil(best.runs * (width / gap) ** 2))} samples"
    return (head + f"the sample is too small to name the lowest p95 ISE: {lab(best.controller)} {best.ise_p95:.4g} "
            f"[{best.ise_p95_lo:.4g}, {best.ise_p95_hi:.4g}] and {lab(runner.controller)} {runner.ise_p95:.4g} "
            f"[{runner.ise_p95_lo:.4g}, {runner.ise_p95_hi:.4g}] overlap; {need} would settle it.")


PERMUTATIONS = 999
# what a plant without forces (the kinematic one) does not use: it has no mass, servo or pushes
FORCE_PARAMETERS = ("applied.mass", "applied.kv", "push.force", "robot.mass", "robot.kv", "robot.force_limit",
                    "robot.pretension", "robot.t_max")


def spearman_permutation(x, y, permutations: int = PERMUTATIONS, seed: int = 0) -> tuple[float, float]:
    """Spearman's ρ of x and y and its two-sided permutation p-value: (1 + #{|ρ*| >= |ρ|}) /
    (1 + permutations) over `permutations` shuffles of y's ranks (seeded: the same table
    gives the same p)."""

    rx, ry = stats.rankdata(x), stats.rankdata(y)
    rx, ry = rx - rx.mean(), ry - ry.mean()
    den = float(np.sqrt((rx @ rx) * (ry @ ry)))
    if den == 0:
        return float("nan"), 1.0
    rho = float(rx @ ry) / den
    rng = np.random.default_rng(seed)
    perm = np.array([rng.permutation(ry) for _ in range(permutations)])
    null = perm @ rx / den
    return rho, float((1 + np.sum(np.abs(null) >= abs(rho) - 1e-12)) / (1 + permutations))


def uses(plant: str, controller: str, parameter: str, forces: bool) -> bool:
    """Whether a run of this plant and controller uses the parameter: `plant.<name>.*` and
    `controller.<name>.*` only their own part's runs, FORCE_PARAMETERS only plants with forces."""
    kind, _, rest = parameter.partition(".")
    if kind in ("plant", "controller") and "." in rest:
        return rest.split(".", 1)[0] == (plant if kind == "plant" else controller)
    return forces or parameter not in FORCE_PARAMETERS


def drivers(df, params: list[str]):
    """Spearman rank correlation of each parameter's applied value with ISE (x + y) per
    (scenario, plant, controller), with its permutation p-value; a parameter the run does
    not use (`uses`) is left out."""

    ok = df[df["status"] == "ok"]
    out = []
    for (sc, pl, c), g in ok.groupby(["scenario", "plant", "controller"], sort=True):
        forces = has_forces(pl) if pl in plants else True
        for p in params:
            if not uses(pl, c, p, forces):
                continue
            if p in g and g[p].nunique() > 1 and g["ise"].nunique() > 1:
                rho, pv = spearman_permutation(g[p].to_numpy(dtype=float), g["ise"].to_numpy(dtype=float))
                out.append({"scenario": sc, "plant": pl, "controller": c, "parameter": p, "spearman_ise": rho,
                            "p_value": pv, "samples": int(len(g))})
    return pd.DataFrame(out)


def driver_parameters(df) -> list[str]:
    """The columns drivers are taken from: the applied values (the integer delay, not its
    draw; the anchor offsets as their RMS) and the grid's controller and plant fields."""
    skip = {"applied.seed"}
    cols = [c for c in df.columns if c.startswith("applied.") and c not in skip and not c.startswith("applied.anchor_")
            and not c.startswith("applied.push")]
    cols += [c for c in df.columns if c in ("anchor_error_rms", "push.force") or c.startswith(("controller.", "plant."))]
    if not any(c.startswith("applied.") for c in df.columns):  # a table written before the applied values existed
        cols += [c for c in df.columns if c.startswith(("robot.", "scenario."))]
    return cols


def report(study_dir: Path) -> str:

    spec = parse_spec_light(json.loads((study_dir / "spec.json").read_text())["spec"])
    df = read_table(study_dir)
    lab = lambda c: controllers.label(c) if c in controllers else c  # noqa: E731
    head = [f"# Study {spec.name}: {spec.n_samples} samples × {len(spec.scenarios)} scenarios × "
            f"{len(spec.controllers)} controllers × {len(spec.plants)} plants", "",
            f"Rows: {len(df)} ({int((df['status'] == 'ok').sum())} ok, {int((df['status'] == 'failed').sum())} failed, "
            f"{int((df['status'] == 'refused').sum())} refused before simulating). Seed {spec.seed}. "
            f"Uncertain: {', '.join(spec.uncertain) or 'none'}; grid: {', '.join(spec.grid) or 'none'}.", ""]
    if not (df["status"] == "ok").any():  # nothing to summarise: say why, from the rows' own messages
        why = df["message"].value_counts().head(3)
        return "\n".join(head + ["No run completed, so there is no statistic to report. The most frequent reasons:", ""]
                         + [f"- {n} rows: {m}" for m, n in why.items()]) + "\n"
    params = driver_parameters(df)
    s, r, dr = summary(df), rank_first(df), drivers(df, params)
    parts = head + [
             f"## ISE (x + y), max deviation after {TRANSIENT_S:g} s (m), min tension after {TRANSIENT_S:g} s (N): "
             "mean / p5 / p50 / p95", ""]
    def cell(x, m, q):
        v = f"{getattr(x, f'{m}_{q}'):.4g}"
        if m == "ise" and q in ("p50", "p95"):  # with its bootstrap 95 % interval
            v += f" [{getattr(x, f'ise_{q}_lo'):.3g}, {getattr(x, f'ise_{q}_hi'):.3g}]"
        return v

    rows = [[x.scenario, x.plant, lab(x.controller), str(x.runs)]
            + [cell(x, m, q) for m in ("ise", "max_deviation", "tension_min") for q in ("mean", "p5", "p50", "p95")]
            for x in s.itertuples()]
    parts += [markdown_table(["scenario", "plant", "controller", "runs"] + [f"{m} {q}" for m in ("ISE", "max dev", "min T")
                                                                          for q in ("mean", "p5", "p50", "p95")], rows),
              "", f"ISE p50 and p95 with their percentile-bootstrap {LEVEL:.0%} intervals ({BOOTSTRAP} resamples of the "
              "samples); P(first) likewise.", ""]
    parts += ["## Probability of the lowest ISE", ""]
    parts += [markdown_table(["scenario", "plant", "controller", "P(first)", "95 % interval", "samples"],
                             [[x.scenario, x.plant, lab(x.controller), f"{x.p_first:.3f}",
                               f"[{x.p_first_lo:.3f}, {x.p_first_hi:.3f}]", str(x.samples)] for x in r.itertuples()]), ""]
    findings = []
    for (sc, pl), g in s.groupby(["scenario", "plant"]):
        spread = (g["ise_p95"] - g["ise_p5"]) / g["ise_p50"]
        steady = g.loc[spread.idxmin()]
        findings.append(f"- {p95_finding(g, lab)} Relative spread (p95 − p5)/p50: narrowest {lab(steady.controller)} "
                        f"({spread.min():.3f}); each: "
                        + ", ".join(f"{lab(c)} {v:.3f}" for c, v in zip(g["controller"], spread)) + ".")
    parts += ["## What the numbers show", "", *findings, ""]
    if len(dr):
        parts += ["## Which uncertainty drives ISE (Spearman rank correlation of the applied values)", ""]
        top = dr.loc[dr.groupby(["scenario", "plant", "controller"])["spearman_ise"].apply(lambda v: v.abs().idxmax())]
        parts += [markdown_table(["scenario", "plant", "controller", "strongest parameter", "ρ", "p (permutation)"],
                                 [[x.scenario, x.plant, lab(x.controller),
                                   x.parameter if x.p_value < 0.05 else f"{x.parameter} (not significant)",
                                   f"{x.spearman_ise:+.3f}", f"{x.p_value:.3g}"]
                                  for x in top.itertuples()]), ""]
        parts += [f"ρ against ISE x + y, p from {PERMUTATIONS} permutations; a plant without forces is not correlated "
                  "with the mass, the servo or the push, which it does not use.", ""]
        parts += ["All correlations: drivers.csv. Figures: study_ise.png (ECDF of ISE per controller).", ""]
    delays = sorted({int(v) for v in df["applied.delay"].dropna()}) if "applied.delay" in df else [0]
    try:

        poles = poles_table(sample_config(spec, spec.scenarios[0], 0), delays=tuple(delays))
    except (ConfigError, ValueError):
        poles = []
    if poles:
        parts += ["## Linear analysis at the delays the study applied (sampled kinematic plant, nominal gains)", "",
                  poles_markdown(poles), "", *poles_findings(poles), ""]
    s.to_csv(study_dir / "summary.csv", index=False)
    r.to_csv(study_dir / "rank_first.csv", index=False)
    dr.to_csv(study_dir / "drivers.csv", index=False)
    _ecdf_figure(df, study_dir / "study_ise.png")
    return "\n".join(parts) + "\n"


def _ecdf_figure(df, path: Path):

    plt = pyplot()
    ok = df[df["status"] == "ok"]
    groups = sorted(ok.groupby(["scenario", "plant"]).groups)
    if not groups:
        return None
    fig, axes = plt.subplots(1, len(groups), figsize=(PAGE, 2.2), squeeze=False)
    for ax, (sc, pl) in zip(axes[0], groups):
        g = ok[(ok.scenario == sc) & (ok.plant == pl)]
        for c, gc in g.groupby("controller"):
            v = np.sort(gc["ise"].to_numpy())
            col = controllers.color(c)[:3] if c in controllers else None
            ax.step(v, np.arange(1, len(v) + 1) / len(v), where="post", color=col,
                    label=controllers.label(c) if c in controllers else c)
        ax.set_xscale("log")
        ax.set_title(f"{sc}, {pl}")
        ax.set_xlabel("ISE x + y")
    axes[0, 0].set_ylabel("fraction of samples")
    axes[0, 0].legend(loc="lower right")
    return save_figure(fig, path)


# ---- command line ----

def load_spec(arg: str) -> dict:
    if arg in BUILTIN:
        return json.loads(json.dumps(BUILTIN[arg]))
    p = Path(arg)
    d = read_document(p, "study spec", unreadable=lambda exc: f"no built-in study {arg!r} (built-ins: "
                      f"{', '.join(BUILTIN)}) and cannot read it as a file: {exc.strerror}")
    if not isinstance(d, dict):
        raise ConfigError(f"study spec {p} must be a table of keys (scenarios, controllers, ...), not a "
                          f"{type(d).__name__}")
    return d


def _grid_arg(text: str) -> tuple[str, list]:
    if "=" not in text:
        raise argparse.ArgumentTypeError(f"expected FIELD=V1,V2,..., got {text!r}")
    k, _, v = text.partition("=")
    vals = []
    for x in v.split(","):
        try:
            vals.append(json.loads(x))
        except ValueError:
            vals.append(x)
    return k.strip(), vals


def saved_spec(study_dir: Path, what: str, build: bool = False) -> tuple[dict, Spec]:
    """A study directory's spec.json, checked as a new spec is (an edited or damaged one is
    refused in one line), on the robot file's copy the directory keeps."""
    study_dir = Path(study_dir)
    try:
        saved = json.loads((study_dir / "spec.json").read_text(encoding="utf-8"))
    except (OSError, ValueError, UnicodeDecodeError):
        raise ConfigError(f"{what} {study_dir}: not a study directory (no readable spec.json)") from None
    if not isinstance(saved, dict) or not isinstance(saved.get("spec"), dict):
        raise ConfigError(f"{what} {study_dir}: its spec.json holds no study spec (a table with a 'spec' table)")
    d = dict(saved["spec"])
    if isinstance(d.get("robot", "cddr4"), str):
        d["robot"] = robot_of_copy(d.get("robot", "cddr4"), study_dir, saved.get("robot_file"))
    try:
        spec = parse_spec(d, build=build)
    except ConfigError as exc:
        raise ConfigError(f"{what} {study_dir}: its spec.json: {exc}") from None
    batch = saved.get("batch", 4)
    if isinstance(batch, bool) or not isinstance(batch, int) or batch < 1:
        raise ConfigError(f"{what} {study_dir}: its spec.json: batch must be a whole number >= 1, got {batch!r}")
    return saved, spec


def rerun_config(study_dir: Path, row: int):
    """The RunConfig of one row of a study directory: its sample's config with only the
    row's controller and plant (the numbers of a run depend on nothing else)."""

    _, spec = saved_spec(study_dir, "rerun")
    sample, scenario, controller, plant = row_of(spec, row)
    cfg = sample_config(spec, scenario, sample)
    return dc.replace(cfg, controllers=(controller,), plants=(plant,),
                      controller_params={controller: cfg.controller_params[controller]},
                      plant_params={plant: cfg.plant_params[plant]})


def rerun_main(argv: list[str], command_line: bool = False) -> int:
    """python -m cddr_mj.study rerun STUDY_DIR ROW [--out DIR]: an ordinary run directory of
    one row (its config.json holds every applied value; its ISE equals the row's)."""

    prog = f"{PROG} rerun"
    p = flags.Parser(prog=prog, description=rerun_main.__doc__)
    p.add_argument("study_dir", type=Path)
    p.add_argument("row", type=flags.integer, help="the row's id (the `row` column)")
    p.add_argument("--out", type=flags.out_dir, default=Path("runs"))
    p.add_argument("--no-video", action="store_true")
    if command_line:
        install()  # SIGINT, SIGTERM, SIGHUP -> Interrupted, as `study` and `run` handle them
        flags.tolerant_stdout()
    try:
        a = p.parse_args(argv)
        cfg = rerun_config(a.study_dir, a.row)
        if a.no_video:

            cfg = dc.replace(cfg, output=dc.replace(cfg.output, video=dc.replace(cfg.output.video, enabled=False)))

        check_writable(a.out)
        path, results = run_execute(cfg, a.out, quiet=True, name=f"{Path(a.study_dir).name}-row{a.row}")
    except SystemExit as exc:
        return int(exc.code or 0)
    except (ConfigError, OSError) as exc:
        flags.print_error(prog, "error", str(exc))
        return 2
    except SimulationError as exc:
        where = getattr(exc, "failed_dir", None)
        flags.print_error(prog, "run failed", f"{exc}" + (f" ({where} is kept)" if where else ""))
        return 1
    except (KeyboardInterrupt, Interrupted) as exc:
        flags.print_error(prog, "interrupted", "any run directory is marked .failed")
        return getattr(exc, "code", 130)
    except Exception as exc:  # a bug, not bad input: one line here, the traceback in the .failed directory
        where = failure_dir(exc, Path(a.out), f"{Path(a.study_dir).name}-row{a.row}")
        flags.print_error(prog, "internal error", f"{type(exc).__name__}: {exc} " +
                          (f"(traceback in {where / 'error.txt'})" if where else "(no traceback kept)"))
        return 1
    (plant, runs), = results.metrics.items()
    (c, m), = runs.items()
    ise = m["ise"]
    flags.safe_print(f"row {a.row}: {c} on {plant}, ISE {' + '.join(f'{k} {v:.10g}' for k, v in ise.items())}; wrote {path}")
    return 0


def main(argv: list[str] | None = None) -> int:

    command_line = argv is None  # the process's own command: signals and stdout are its to handle
    argv = list(sys.argv[1:] if argv is None else argv)
    p = flags.Parser(prog=PROG, description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter,
                   epilog="exit codes: 0 done, 1 failed, 2 bad input, 130 interrupted")
    p.add_argument("spec", nargs="?", help=f"a built-in study ({', '.join(BUILTIN)}) or a TOML/JSON spec file")
    p.add_argument("--samples", type=flags.integer, default=None, help="Monte Carlo samples per grid point")
    p.add_argument("--seed", type=flags.integer, default=None)
    p.add_argument("--duration", type=flags.finite_float("--duration"), default=None, help="simulated time per run, s")
    p.add_argument("--grid", type=_grid_arg, action="append", default=None, metavar="FIELD=V1,V2",
                   help="a grid over a field, e.g. robot.mass=0.05,0.1,0.2 (repeatable)")
    p.add_argument("--out", type=flags.out_dir, default=Path("runs"), help="where the study directory goes")
    p.add_argument("--resume", type=Path, default=None, metavar="DIR", help="finish a study directory")
    p.add_argument("--workers", type=flags.integer, default=None, help="local Dask workers (default: all cores)")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS", help="use this Dask scheduler (tcp://host:8786)")
    p.add_argument("--batch", type=flags.integer, default=4, help="samples per task")
    p.add_argument("--timeout", type=flags.finite_float("--timeout"), default=10.0, help="seconds to reach --scheduler")
    p.add_argument("--quiet", action="store_true")
    if argv and argv[0] == "rerun":
        return rerun_main(argv[1:], command_line)
    try:
        a = p.parse_args(flags.join_negative_values(argv, p))
        if not a.timeout > 0:
            raise ConfigError(f"--timeout must be > 0 s, got {a.timeout:g}")
        if a.scheduler is not None:
            check_scheduler_address(a.scheduler)
        if a.workers is not None and a.workers < 1:
            raise ConfigError("--workers must be >= 1")
        if a.batch < 1:
            raise ConfigError("--batch must be >= 1")
        if a.resume is not None:
            saved, spec = saved_spec(a.resume, "--resume", build=True)
            a.batch = int(saved.get("batch", a.batch))  # the part files are numbered by the study's own batches
            study_dir = a.resume
        else:
            if not a.spec:
                raise ConfigError("name a study: robustness, or a spec file (see --help)")
            d = load_spec(a.spec)
            for k, v in (("samples", a.samples), ("seed", a.seed), ("duration", a.duration)):
                if v is not None:
                    d[k] = v
            if a.grid:
                d["grid"] = {**d.get("grid", {}), **dict(a.grid)}
            spec = parse_spec(d)
            if a.workers is not None and a.workers < 1:
                raise ConfigError("--workers must be >= 1")
            if a.batch < 1:
                raise ConfigError("--batch must be >= 1")
            if a.scheduler:  # reach it before writing anything
                client, _ = dask_client(None, a.scheduler, a.timeout)
                client.close()
            check_writable(a.out)
            study_dir = a.out / f"study-{spec.name}-{utc_stamp()}"
            n = 2
            while study_dir.exists():
                study_dir = a.out / f"study-{spec.name}-{utc_stamp()}-{n}"
                n += 1
            study_dir.mkdir()
            robot_file = copy_robot_file(spec.robot, study_dir)  # rerun and --resume read the copy
            (study_dir / "spec.json").write_text(json.dumps({"spec": spec.to_dict(), "hash": spec_hash(spec), "batch": a.batch,
                                                             "robot_file": robot_file}, indent=2, sort_keys=True) + "\n")
    except SystemExit as exc:
        return int(exc.code or 0)
    except (ConfigError, OSError) as exc:
        flags.print_error(PROG, "error", str(exc))
        return 2
    t0 = time.perf_counter()

    if command_line:
        install()
        flags.tolerant_stdout()
    try:
        execute(spec, study_dir, a.workers, a.scheduler, a.batch, a.quiet, a.timeout)
        text = report(study_dir)
        (study_dir / "report.md").write_text(text)

        write_index(study_dir)
    except ConfigError as exc:
        flags.print_error(PROG, "error", str(exc))
        return 2
    except (KeyboardInterrupt, Interrupted) as exc:
        flags.print_error(PROG, "interrupted", f"finished batches are kept; resume with --resume {study_dir}")
        return getattr(exc, "code", 130)
    if not a.quiet:
        try:
            flags.safe_print(text, f"wrote {study_dir} in {time.perf_counter() - t0:.1f} s")
        except OSError:
            pass
    return 0
