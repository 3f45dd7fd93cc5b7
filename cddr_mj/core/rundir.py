"""Run directories that are either complete or clearly marked failed.

Work is written into `.<name>.partial/`; on success it is renamed to `<name>/`, on
failure to `<name>.failed/` with `error.txt`. Nothing half-written looks complete."""

from __future__ import annotations

import contextlib
import datetime as _dt
import errno
import json
import os
import shutil
import traceback
from pathlib import Path

from cddr_mj.core.signals import check as check_interrupt


def utc_stamp(now: _dt.datetime | None = None) -> str:
    now = now or _dt.datetime.now(_dt.timezone.utc)
    return now.strftime("%Y%m%dT%H%M%SZ")


def write_json(path: Path, obj) -> None:
    """Sorted keys and no NaN: the same results give the same bytes."""
    Path(path).write_text(json.dumps(obj, indent=2, sort_keys=True, allow_nan=False) + "\n")


def check_writable(out: Path) -> None:
    """Raise OSError with a clear message if runs cannot be written under `out`."""
    if str(out).strip() == "":
        raise OSError("--out is empty; name a directory (default: runs)")
    try:
        out.mkdir(parents=True, exist_ok=True)
        probe = out / f".write-test-{os.getpid()}"
        probe.write_text("")
        probe.unlink()
    except OSError as exc:
        raise OSError(f"cannot write runs into {out}: {exc.strerror or exc}; choose another --out") from None


def os_error_line(exc: OSError, out: Path) -> str:
    """One line for an OSError while a run writes under `out`: a full disk names the disk
    (its free space) and the file being written; others as they are."""
    if exc.errno in (errno.ENOSPC, errno.EDQUOT):
        try:
            free = f"{shutil.disk_usage(out).free / 1e6:.0f} MB free"
        except OSError:
            free = "its free space unknown"
        what = f" while writing {exc.filename}" if exc.filename else ""
        return (f"no space left on the disk that holds {out} ({free}){what}: free some space there or choose "
                "another --out")
    return str(exc)


class RunDir:
    def __init__(self, out: Path, name: str):
        out = Path(out)
        check_writable(out)
        base, n = name, 1
        while True:  # atomic: mkdir of the .partial claims the name; a taken one gets a suffix
            if not any((out / f"{name}{suffix}").exists() for suffix in ("", ".failed")):
                try:
                    (out / f".{name}.partial").mkdir()
                    break
                except FileExistsError:
                    pass
            n += 1
            name = f"{base}-{n}"
        self.name = name
        self.final = out / name
        self.failed = out / f"{name}.failed"
        self.path = out / f".{name}.partial"

    def file(self, rel: str) -> Path:
        return self.path / rel

    def write_json(self, rel: str, obj) -> None:
        write_json(self.file(rel), obj)

    def write_text(self, rel: str, text: str) -> None:
        self.file(rel).write_text(text)

    def complete(self) -> Path:
        check_interrupt()  # a signal whose first raise was lost: the run was not finished
        try:
            self.path.rename(self.final)
        except OSError:  # e.g. the final name was taken meanwhile: keep the result, under the next free name
            n = 2
            while (self.final.parent / f"{self.name}-{n}").exists():
                n += 1
            self.final = self.final.parent / f"{self.name}-{n}"
            self.path.rename(self.final)
        return self.final

    def fail(self, exc: BaseException) -> Path:
        try:
            exc.failed_dir = self.failed  # where its traceback went (failure_dir reads it)
        except AttributeError:
            pass
        err = "".join(traceback.format_exception_only(type(exc), exc)).strip()
        if type(exc).__name__ in ("Interrupted", "KeyboardInterrupt"):
            err = f"interrupted: {exc or 'KeyboardInterrupt'}"
        try:
            (self.path / "error.txt").write_text(err + "\n\n" + traceback.format_exc())
        except OSError:  # a full disk: the directory is still marked failed, by its name
            pass
        try:
            self.path.rename(self.failed)
        except OSError:
            shutil.rmtree(self.path, ignore_errors=True)
        return self.failed


@contextlib.contextmanager
def run_directory(out: Path, name: str):
    """`with run_directory(out, name) as rd:` work in rd.path; on leaving, the directory is
    renamed complete, or on any exception marked failed (and the exception goes on)."""
    rd = RunDir(out, name)
    try:
        yield rd
        check_interrupt()
    except BaseException as exc:
        rd.fail(exc)
        raise
    rd.complete()


def failure_dir(exc: BaseException, out: Path, name: str) -> Path | None:
    """The .failed directory that holds `exc`'s traceback: the run's own, or, when the error
    came before any run directory existed, `<out>/<name>.failed/` made for it now (call it
    from the `except` block that caught `exc`). None if nothing can be written there."""
    d = getattr(exc, "failed_dir", None)
    if d is not None and Path(d).is_dir():
        return Path(d)
    try:
        return RunDir(out, name).fail(exc)
    except OSError:
        return None
