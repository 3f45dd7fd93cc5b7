"""One path for SIGINT, SIGTERM and SIGHUP: each becomes an `Interrupted` exception in the
main process (a BaseException, so the run directory is marked failed with the reason and
no handler mistakes it for a bug); child processes ignore SIGINT (no tracebacks from
them), die with their parent (PR_SET_PDEATHSIG), and are terminated by it."""

from __future__ import annotations

import contextlib
import ctypes
import os
import signal
import sys
import warnings
EXIT = {signal.SIGINT: 130, signal.SIGTERM: 143, signal.SIGHUP: 129}


class Interrupted(BaseException):
    def __init__(self, signum: int):
        self.signum = signum
        self.code = EXIT.get(signum, 128 + signum)
        super().__init__(f"interrupted by {signal.Signals(signum).name}")


def interrupt_in(exc: BaseException) -> BaseException | None:
    """The Interrupted (or KeyboardInterrupt) behind `exc`, if a signal caused it. Python
    wraps one in ways that hide it: 3.11 chains one raised while a class is created
    (`__set_name__`, seen when a signal landed during matplotlib's import) into a
    RuntimeError, and ctypes turns one raised while it converts an argument into an
    `ArgumentError("argument 1: Interrupted: ...")` that keeps no chain (seen in CI: a
    SIGHUP'd run that ended "internal error", exit 1). So once a signal has arrived, any
    exception is its consequence."""
    seen = set()
    while exc is not None and id(exc) not in seen:
        if isinstance(exc, (Interrupted, KeyboardInterrupt)):
            return exc
        seen.add(id(exc))
        exc = exc.__cause__ or exc.__context__
    return Interrupted(_first) if _first is not None else None


@contextlib.contextmanager
def surfaced():
    """`with surfaced():` around a command's body: an exception that a signal caused, however
    wrapped (`interrupt_in`), leaves as that Interrupted, so that the command's handlers
    report it as interrupted, with its exit code, and not as bad input or a bug."""
    try:
        yield
    except Exception as exc:
        signalled = interrupt_in(exc)
        if signalled is not None:
            raise signalled from None
        raise


_first: int | None = None  # the signal being handled, once one has arrived


def _raise(signum, frame):
    """The first signal becomes Interrupted; any later one (a burst: three SIGINTs within
    1 ms left a `.partial` directory, the second one landing inside the clean-up that marks
    it failed) is ignored, so that the clean-up finishes."""
    global _first
    if _first is not None:
        return
    _first = signum
    # what a library warns while the signal unwinds it is its consequence, as any exception is
    # (matplotlib printed "Unable to import Axes3D" when a SIGHUP landed in its import): the
    # command's one line says interrupted
    warnings.simplefilter("ignore")
    raise Interrupted(signum)


def check() -> None:
    """Raise Interrupted again if a signal has arrived: its first raise can be lost. CPython
    runs a handler wherever the main thread next evaluates Python code, a finalizer
    included, and an exception raised in a `__del__` or a weakref callback is printed as
    "Exception ignored" and dropped; the later signals are ignored (`_raise`), so the run
    would go on and end complete (the likely cause of a CI failure: a SIGHUP'd run that
    wrote its directory and took 18 s to end).
    Called where a command waits and before a run directory is marked complete."""
    if _first is not None:
        raise Interrupted(_first)


def _unraisable(info) -> None:
    """An Interrupted dropped in a finalizer is not printed ("Exception ignored ..."): check()
    raises it again where the command can report it in one line."""
    if not isinstance(info.exc_value, Interrupted):
        sys.__unraisablehook__(info)


def install() -> None:
    """In the CLI's main process: turn the three signals into Interrupted."""
    global _first
    _first = None
    sys.unraisablehook = _unraisable
    for s in EXIT:
        signal.signal(s, _raise)


def ignore_late() -> None:
    """Once a command has finished: the three signals are ignored, so that one arriving
    during interpreter shutdown (which restores the default handlers: seen, a burst of
    SIGINTs then killed a finished run with -2) cannot undo the outcome."""
    for s in EXIT:
        signal.signal(s, signal.SIG_IGN)


def finish(code: int):
    """The end of a command run with `python -m`: late signals ignored (`ignore_late`), and
    a stdout closed under it (`>&-`, a reader gone) costs nothing: the exit code stays the
    command's."""
    ignore_late()
    try:
        sys.stdout.flush()
    except (OSError, ValueError, AttributeError):  # AttributeError: a closed stdout (>&-) is None
        sys.stdout = open(os.devnull, "w")
    sys.exit(code)


def child_init() -> None:
    """In a worker process: no KeyboardInterrupt traceback, and end with the parent."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    signal.signal(signal.SIGHUP, signal.SIG_DFL)
    try:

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


def exit_now(code: int) -> None:
    """After an interrupt has been reported and the run directory marked: flush the standard
    streams and end the process with `code` at once. Interpreter shutdown would join a process
    pool's management thread and run its atexit hook, which can block for ever on the pipe of
    a worker killed mid-task (seen: a SIGHUP'd run left orphaned in a futex wait) or print a
    traceback from a closed pipe (seen: "Exception ignored in ... _python_exit")."""
    for f in (sys.stdout, sys.stderr):
        try:
            f.flush()
        except (OSError, ValueError, AttributeError):  # a closed stream is None
            pass
    os._exit(code)
