"""One path for SIGINT, SIGTERM and SIGHUP: each becomes an `Interrupted` exception in the
main process (a BaseException, so the run directory is marked failed with the reason and
no handler mistakes it for a bug); child processes ignore SIGINT (no tracebacks from
them), die with their parent (PR_SET_PDEATHSIG), and are terminated by it."""

from __future__ import annotations

import signal

EXIT = {signal.SIGINT: 130, signal.SIGTERM: 143, signal.SIGHUP: 129}


class Interrupted(BaseException):
    def __init__(self, signum: int):
        self.signum = signum
        self.code = EXIT.get(signum, 128 + signum)
        super().__init__(f"interrupted by {signal.Signals(signum).name}")


def _raise(signum, frame):
    raise Interrupted(signum)


def install() -> None:
    """In the CLI's main process: turn the three signals into Interrupted."""
    for s in EXIT:
        signal.signal(s, _raise)


def child_init() -> None:
    """In a worker process: no KeyboardInterrupt traceback, and end with the parent."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    signal.signal(signal.SIGHUP, signal.SIG_DFL)
    try:
        import ctypes

        ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        pass


def terminate_pool(executor) -> None:
    """Stop a ProcessPoolExecutor's workers now (on an interrupt)."""
    procs = list(getattr(executor, "_processes", {}).values())
    executor.shutdown(wait=False, cancel_futures=True)
    for p in procs:
        try:
            p.terminate()
        except (OSError, ValueError):
            pass
    for p in procs:
        try:
            p.join(5)
        except (OSError, ValueError, AssertionError):
            pass
