"""Arrays moved out of a process's own memory into one unlinked temporary file, mapped
read-only. A forked worker shares such a mapping without counting it as its own resident
memory until it reads a page (fork copies the page tables of private memory, not of a
shared file mapping), and the kernel can write its pages back to the file under memory
pressure. A run's dense records go there before its figures and video are forked off, so
that the workers' memory does not grow with the run's length.

The arrays read back are plain read-only ndarrays, equal to the originals bit for bit; the
file has no name (it disappears with its last mapping, or with the process). Pages a
process has read count in its resident memory until `drop_pages` lets them go (they stay in
the file and the page cache): a process that reads the records one after another, or a
video's frames in order, calls it between them, so that what it holds does not grow with
the run's length."""

from __future__ import annotations

import contextlib
import ctypes
import gc
import mmap
import tempfile
import weakref
from functools import lru_cache
from pathlib import Path
from typing import Sequence

import numpy as np

ALIGN = 64  # bytes: each array starts on a cache line
SMALLEST = 1 << 16  # bytes: smaller arrays stay in memory (a page table entry or two)


_MAPS: weakref.WeakSet = weakref.WeakSet()  # this process's mappings of to_file (a fork inherits them)


def _mapping(a) -> mmap.mmap | None:
    """The mapping of to_file that the array `a` views, or None."""
    while a is not None:
        if isinstance(a, mmap.mmap):
            return a if a in _MAPS else None
        a = a.obj if isinstance(a, memoryview) else getattr(a, "base", None)  # np.frombuffer's base: a memoryview
    return None


def to_file(arrays: Sequence[np.ndarray], folder: Path | str | None = None) -> list[np.ndarray]:
    """The arrays as read-only views of one unlinked file in `folder` (default: the system's
    temporary folder), each equal to its original; arrays under SMALLEST bytes, and those
    already in such a file, are returned as they are. A full or unwritable disk raises
    OSError."""
    arrays = list(arrays)
    big = [i for i, a in enumerate(arrays)
           if isinstance(a, np.ndarray) and a.nbytes >= SMALLEST and _mapping(a) is None]
    if not big:
        return arrays
    offsets, end = [], 0
    for i in big:
        end = -(-end // ALIGN) * ALIGN
        offsets.append(end)
        end += arrays[i].nbytes
    with tempfile.TemporaryFile(dir=folder) as f:
        for i, off in zip(big, offsets):
            f.seek(off)
            f.write(memoryview(np.ascontiguousarray(arrays[i])).cast("B"))
        f.truncate(end)
        f.flush()
        mm = mmap.mmap(f.fileno(), end, access=mmap.ACCESS_READ)  # the mapping outlives the descriptor
    _MAPS.add(mm)
    out = list(arrays)
    for i, off in zip(big, offsets):
        a = arrays[i]
        out[i] = np.frombuffer(mm, dtype=a.dtype, count=a.size, offset=off).reshape(a.shape)
    return out


def drop_pages() -> None:
    """Let go of this process's resident pages of every mapping of to_file (MADV_DONTNEED:
    the data stays in the file, and a later read faults it back from the page cache). Where
    the platform has no madvise, nothing changes."""
    advice = getattr(mmap, "MADV_DONTNEED", None)
    if advice is None:
        return
    for mm in list(_MAPS):
        try:
            mm.madvise(advice)
        except (OSError, ValueError):  # ValueError: a mapping closed meanwhile
            pass


M_MMAP_THRESHOLD = -3  # glibc's mallopt parameter
MAPPED_FROM = 4 << 20  # bytes
RECEIVED_FROM = 1 << 18  # bytes: while records arrive (`receiving`)


@lru_cache(maxsize=None)
def _libc_function(name: str):
    """The C library's function `name` among the process's own symbols, or None (a C
    library without it, or a platform without them)."""
    try:
        return getattr(ctypes.CDLL(None), name, None)
    except (OSError, TypeError):
        return None


def map_large_blocks(smallest: int = MAPPED_FROM) -> None:
    """Blocks of `smallest` bytes and more get a mapping of their own, handed back to the
    system when freed (glibc; elsewhere nothing changes). glibc's own threshold rises to the
    largest block freed, up to 32 MiB: a run's records, received from its workers by the
    pool's thread (16 MB a run of kntu's default square), then came from that thread's heap
    and could stay resident once freed (28 MB in one of four runs), to be copied into every
    worker forked after. Idempotent."""
    mallopt = _libc_function("mallopt")
    if mallopt is not None:
        mallopt(M_MMAP_THRESHOLD, int(smallest))


@contextlib.contextmanager
def receiving(smallest: int = RECEIVED_FROM):
    """Within: blocks of `smallest` bytes and more are mapped on their own (map_large_blocks),
    then MAPPED_FROM again. A process that receives records (arrays of 0.3-2 MB each), moves
    them to disk and frees them keeps none of them in its heap: at MAPPED_FROM, the heap
    kept 7 MB more at the full length of a default square than at half (fragments between
    the arrays), which every worker forked after copied. Not for the workers: a freshly
    mapped block costs a page fault per page at each allocation."""
    map_large_blocks(smallest)
    try:
        yield
    finally:
        map_large_blocks()


def release() -> None:
    """Collect garbage and hand the heap's free pages back to the system (glibc's
    malloc_trim; elsewhere the collection alone): what a fork would otherwise copy the page
    tables of, and count in each worker's resident memory."""
    gc.collect()
    trim = _libc_function("malloc_trim")
    if trim is not None:
        trim(0)
