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

import argparse
import dataclasses as dc
import json
import sys
import time
from pathlib import Path

from cddr_mj.core.errors import ConfigError
from cddr_mj.pipeline.experiment import execute as run_execute
from cddr_mj.model.robot import copy_robot_file, robot_of_copy
from cddr_mj.core.rundir import check_writable, failure_dir, utc_stamp
from cddr_mj.core.signals import Interrupted, install, surfaced
from cddr_mj.sim.simulation import SimulationError
from cddr_mj.core import flags
from cddr_mj.outputs.html import write_index
from cddr_mj.studies.spec import PROG, BUILTIN, Spec, row_of, spec_hash, load_spec
from cddr_mj.studies.draws import parse_spec, sample_config
from cddr_mj.studies.execution import check_scheduler_address, dask_client, execute
from cddr_mj.studies.study_report import report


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
    p.add_argument("study_dir", type=Path, help="a study directory (what python -m cddr_mj.study wrote)")
    p.add_argument("row", type=flags.integer, help="the row's id (the `row` column)")
    p.add_argument("--out", type=flags.out_dir, default=Path("runs"), help="where the run directory goes (default: runs)")
    p.add_argument("--no-video", action="store_true", help="write no video")
    if command_line:
        install()  # SIGINT, SIGTERM, SIGHUP -> Interrupted, as `study` and `run` handle them
        flags.tolerant_stdout()
    try:
        with surfaced():  # a signal, however wrapped, ends as interrupted
            a = p.parse_args(argv)
            cfg = rerun_config(a.study_dir, a.row)
            # a study's rows write no outputs; the rerun is an ordinary run directory: figures, and
            # the video unless --no-video
            cfg = dc.replace(cfg, output=dc.replace(cfg.output, figures=True,
                                                    video=dc.replace(cfg.output.video, enabled=not a.no_video)))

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
    p.add_argument("--dashboard", action="store_true",
                   help="open the local cluster's Dask dashboard (on 127.0.0.1 only: reach it from elsewhere through "
                        "an SSH tunnel) and print its link; without it no dashboard port is opened")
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
            base, n = f"study-{spec.name}-{utc_stamp()}", 1
            while True:  # mkdir claims the name: a study started in the same second takes the next
                study_dir = a.out / (base if n == 1 else f"{base}-{n}")
                try:
                    study_dir.mkdir()
                    break
                except FileExistsError:
                    n += 1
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
        with surfaced():  # a signal, however wrapped, ends as interrupted
            execute(spec, study_dir, a.workers, a.scheduler, a.batch, a.quiet, a.timeout, a.dashboard)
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
