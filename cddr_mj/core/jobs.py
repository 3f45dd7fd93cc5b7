"""Independent jobs (the video's chunks, the figures) run by forked worker processes, each
taking the next job from a shared counter, so that the cores stay busy until the last job
whatever each job costs. Jobs are closures: forked children inherit them (and the results
they read) without pickling."""

from __future__ import annotations

import multiprocessing as mp
import os
import pickle
import traceback
import tempfile
from pathlib import Path
from typing import Callable, Sequence
from cddr_mj.core.errors import ConfigError, PluginError
from cddr_mj.core.signals import check as check_interrupt, child_init
from cddr_mj.core.spill import drop_pages

Job = Callable[[], None]
# a worker's exceptions that the parent raises as they are, not as "failed in a worker": the
# disk's (OSError: full, unwritable) and the user's (bad input, a plug-in's own failure)
PASSED = (OSError, ConfigError, PluginError)



def fork_context():
    """multiprocessing's fork context where the platform has one (else None: run here)."""

    return mp.get_context("fork") if "fork" in mp.get_all_start_methods() else None

def _worker(jobs: Sequence[Job], counter, finish: Sequence[Callable[[], None]], errors) -> None:
    """Take jobs until none is left; a failure is written to `errors/<pid>.txt` (its one
    line, then the traceback) for the parent to report, and ends this worker."""

    child_init()
    try:
        try:
            while True:
                with counter.get_lock():
                    i = counter.value
                    counter.value += 1
                if i >= len(jobs):
                    break
                jobs[i]()
                drop_pages()  # what the job read of the records on disk: the next job starts without it
        finally:
            for f in finish:
                f()
    except BaseException as exc:
        line = "".join(traceback.format_exception_only(type(exc), exc)).strip().splitlines()[-1]
        try:
            with open(os.path.join(errors, f"{os.getpid()}.txt"), "w") as f:
                f.write(line + "\n" + traceback.format_exc())
            if isinstance(exc, PASSED):  # the parent raises it as it is (a full disk, a user's error)
                with open(os.path.join(errors, f"{os.getpid()}.pickle"), "wb") as f:
                    pickle.dump(exc, f)
        except Exception:  # nothing can be written (a full disk): the exit code alone tells
            pass
        os._exit(1)


def run_jobs(jobs: Sequence[Job], workers: int, finish: Sequence[Callable[[], None]] = (), what: str = "a job",
             here: Sequence[Job] = ()) -> None:
    """Run every job, on `workers` forked processes when workers > 1 (in this process
    otherwise, or where fork is unavailable); `here` are jobs this process runs itself
    meanwhile. `finish` runs in each process after its last job (closing what the jobs kept
    open). A failed job fails the whole: RuntimeError in a worker, the job's own exception
    here."""
    ctx = fork_context()
    if workers <= 1 or not jobs or ctx is None or (len(jobs) == 1 and not here):
        _run_here([*jobs, *here], finish)
        return

    counter = ctx.Value("i", 0)
    with tempfile.TemporaryDirectory(prefix="cddr-jobs-") as errors:
        procs = [ctx.Process(target=_worker, args=(jobs, counter, finish, errors))
                 for _ in range(min(workers, len(jobs)))]
        for p in procs:
            p.start()
        try:
            _run_here(here, finish if here else ())
            for p in procs:
                while p.exitcode is None:  # short waits: a signal is seen within 0.25 s (core.signals.check)
                    p.join(0.25)
                    check_interrupt()
        except BaseException:
            for p in procs:
                p.terminate()
            for p in procs:
                p.join()
            raise
        bad = [p for p in procs if p.exitcode != 0]
        if bad:
            report = Path(errors, f"{bad[0].pid}.txt")
            text = report.read_text() if report.exists() else f"exit code {bad[0].exitcode}\n"
            line, _, tb = text.partition("\n")
            exc = _passed(Path(errors, f"{bad[0].pid}.pickle"))
            if exc is None:
                exc = RuntimeError(f"{what} failed in a worker process: {line}")
            if tb:
                exc.add_note("in the worker:\n" + tb.rstrip())
            raise exc


def _passed(path: Path) -> BaseException | None:
    """The exception a worker pickled (one of PASSED), or None."""
    try:
        with open(path, "rb") as f:
            exc = pickle.load(f)
    except Exception:
        return None
    return exc if isinstance(exc, PASSED) else None


def _run_here(jobs: Sequence[Job], finish: Sequence[Callable[[], None]]) -> None:
    try:
        for job in jobs:
            job()
            drop_pages()
    finally:
        for f in finish:
            f()
