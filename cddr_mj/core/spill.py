"""Arrays moved out of a process's own memory into one unlinked temporary file, mapped
read-only. A forked worker shares such a mapping without counting it as its own resident
memory until it reads a page (fork copies the page tables of private memory, not of a
shared file mapping), and the kernel can write its pages back to the file under memory
pressure. A run's dense records go there before its figures and video are forked off, so
that the workers' memory does not grow with the run's length.

The arrays read back are plain read-only ndarrays, equal to the originals bit for bit; the
file has no name (it disappears with its last mapping, or with the process)."""

from __future__ import annotations

import ctypes
import gc
import mmap
import tempfile
from functools import lru_cache
from pathlib import Path
from typing import Sequence

import numpy as np

ALIGN = 64  # bytes: each array starts on a cache line
SMALLEST = 1 << 16  # bytes: smaller arrays stay in memory (a page table entry or two)


def to_file(arrays: Sequence[np.ndarray], folder: Path | str | None = None) -> list[np.ndarray]:
    """The arrays as read-only views of one unlinked file in `folder` (default: the system's
    temporary folder), each equal to its original; arrays under SMALLEST bytes are returned
    as they are. A full or unwritable disk raises OSError."""
    arrays = list(arrays)
    big = [i for i, a in enumerate(arrays) if isinstance(a, np.ndarray) and a.nbytes >= SMALLEST]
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
    out = list(arrays)
    for i, off in zip(big, offsets):
        a = arrays[i]
        out[i] = np.frombuffer(mm, dtype=a.dtype, count=a.size, offset=off).reshape(a.shape)
    return out


M_MMAP_THRESHOLD = -3  # glibc's mallopt parameter
MAPPED_FROM = 4 << 20  # bytes


@lru_cache(maxsize=None)
def _libc_function(name: str):
    """The C library's function `name` among the process's own symbols, or None (a C
    library without it, or a platform without them)."""
    try:
        return getattr(ctypes.CDLL(None), name, None)
    except (OSError, TypeError):
        return None


def map_large_blocks() -> None:
    """Blocks of MAPPED_FROM bytes and more get a mapping of their own, handed back to the
    system when freed (glibc; elsewhere nothing changes). glibc's own threshold rises to the
    largest block freed, up to 32 MiB: a run's records, received from its workers by the
    pool's thread (16 MB a run of kntu's default square), then came from that thread's heap
    and could stay resident once freed (28 MB in one of four runs), to be copied into every
    worker forked after. Idempotent."""
    mallopt = _libc_function("mallopt")
    if mallopt is not None:
        mallopt(M_MMAP_THRESHOLD, MAPPED_FROM)


def release() -> None:
    """Collect garbage and hand the heap's free pages back to the system (glibc's
    malloc_trim; elsewhere the collection alone): what a fork would otherwise copy the page
    tables of, and count in each worker's resident memory."""
    gc.collect()
    trim = _libc_function("malloc_trim")
    if trim is not None:
        trim(0)
