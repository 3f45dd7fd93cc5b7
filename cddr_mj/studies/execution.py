"""A study on Dask: batches of samples stepped together, one Parquet part per batch, written
atomically and resumed by what is missing; the client (local workers or a scheduler)."""

from __future__ import annotations

import contextlib
import logging
import os
import sys
import threading
from pathlib import Path

import numpy as np
from tqdm import tqdm

from cddr_mj.core.errors import ConfigError
from cddr_mj.analysis.metrics import metrics, position_deviation
from cddr_mj.pipeline.experiment import validate
from cddr_mj.sim.simulation import SimulationError, simulate_many
from cddr_mj.core.lazy import pandas as pd, parquet as pq
from cddr_mj.studies.spec import METRIC_COLUMNS, Spec, row_id, parse_spec_light, spec_hash, batches
from cddr_mj.studies.draws import sample_values, sample_config, applied_values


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


def run_batch(spec_dict: dict, samples: list[int]) -> list[dict]:
    """Every (scenario, controller, plant) of the given samples: the rows (runs on a worker).
    The runs of one scenario, controller and plant go through one loop together
    (`simulation.simulate_many`; physics: one `mujoco.batch` rollout per sample period)."""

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
                # every run of the batch through one loop (the physics plant: one batch rollout a sample)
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


@contextlib.contextmanager
def _quiet_children():
    """File descriptor 2 is /dev/null inside (the processes started meanwhile keep it), this
    process's own stderr again after."""
    try:
        sys.stderr.flush()
        saved = os.dup(2)
    except (OSError, ValueError):
        yield
        return
    null = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(null, 2)
        yield
    finally:
        os.dup2(saved, 2)
        os.close(saved)
        os.close(null)


def dask_client(workers: int | None, scheduler: str | None, timeout: float, dashboard: bool = False):
    """A Dask client: on `scheduler` (reached within `timeout` s, else one ConfigError line),
    or on a new LocalCluster of `workers` processes on 127.0.0.1, with its dashboard on
    127.0.0.1 only if `dashboard`; (client, cluster or None)."""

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
    # one thread per worker: the runs are single-threaded numpy/MuJoCo. Everything on loopback:
    # the scheduler, the workers, and the scheduler's HTTP server (its health and metrics
    # routes, and the dashboard only when asked), on free ports. The worker processes get
    # /dev/null as their stderr: a Ctrl-C reaches the whole process group, and this process,
    # not each worker, ends the study in one line (a worker still importing printed its
    # KeyboardInterrupt traceback above it); their failures reach the client as results.
    with _quiet_children():
        cluster = LocalCluster(n_workers=workers or os.cpu_count() or 1, threads_per_worker=1, processes=True,
                               host="127.0.0.1", scheduler_port=0, silence_logs=50,
                               scheduler_kwargs={"dashboard": bool(dashboard), "dashboard_address": "127.0.0.1:0"})
    return Client(cluster), cluster


def execute(spec: Spec, study_dir: Path, workers: int | None = None, scheduler: str | None = None,
            batch: int = 4, quiet: bool = False, timeout: float = 10.0, dashboard: bool = False) -> Path:
    """Run the missing batches of `spec` into study_dir/rows/ (one Parquet file per batch);
    `dashboard`: open the local cluster's Dask dashboard on 127.0.0.1 and print its link."""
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
    client, cluster = dask_client(workers, scheduler, timeout, dashboard)
    if dashboard and cluster is not None:
        print(f"study: the Dask dashboard is at {client.dashboard_link} (this machine only)", file=sys.stderr)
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
