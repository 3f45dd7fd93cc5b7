"""Independent jobs (the video's chunks, the figures) run by forked worker processes, each
taking the next job from a shared counter, so that the cores stay busy until the last job
whatever each job costs. Jobs are closures: forked children inherit them (and the results
they read) without pickling."""

from __future__ import annotations

from typing import Callable, Sequence

Job = Callable[[], None]


def _worker(jobs: Sequence[Job], counter, finish: Sequence[Callable[[], None]]) -> None:
    from .signals import child_init

    child_init()
    try:
        while True:
            with counter.get_lock():
                i = counter.value
                counter.value += 1
            if i >= len(jobs):
                break
            jobs[i]()
    finally:
        for f in finish:
            f()


def run_jobs(jobs: Sequence[Job], workers: int, finish: Sequence[Callable[[], None]] = (), what: str = "a job",
             here: Sequence[Job] = ()) -> None:
    """Run every job, on `workers` forked processes when workers > 1 (in this process
    otherwise, or where fork is unavailable); `here` are jobs this process runs itself
    meanwhile. `finish` runs in each process after its last job (closing what the jobs kept
    open). A failed job fails the whole: RuntimeError in a worker, the job's own exception
    here."""
    from .experiment import fork_context

    ctx = fork_context()
    if workers <= 1 or not jobs or ctx is None or (len(jobs) == 1 and not here):
        _run_here([*jobs, *here], finish)
        return
    counter = ctx.Value("i", 0)
    procs = [ctx.Process(target=_worker, args=(jobs, counter, finish)) for _ in range(min(workers, len(jobs)))]
    for p in procs:
        p.start()
    try:
        _run_here(here, finish if here else ())
        for p in procs:
            p.join()
    except BaseException:
        for p in procs:
            p.terminate()
        for p in procs:
            p.join()
        raise
    bad = [p.exitcode for p in procs if p.exitcode != 0]
    if bad:
        raise RuntimeError(f"{what} failed in a worker process (exit code {bad[0]}); see the messages above")


def _run_here(jobs: Sequence[Job], finish: Sequence[Callable[[], None]]) -> None:
    try:
        for job in jobs:
            job()
    finally:
        for f in finish:
            f()
