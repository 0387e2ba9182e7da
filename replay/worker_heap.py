"""Keep frame-sized buffers on the heap in a Dask worker.

Dask's nanny starts every worker with ``MALLOC_TRIM_THRESHOLD_=65536``
(``distributed.nanny.pre-spawn-environ``), so that freed memory goes back to the OS.
Setting any of glibc's malloc thresholds turns off its *dynamic* mmap threshold: every
allocation above 128 KiB is then a fresh ``mmap`` and is page-faulted in anew on first
touch.  A closed-loop run allocates several frame-sized arrays per frame (rendering,
JPEG, resizing), so in a Dask worker it made 25x the page faults of the same run in a
plain process and took 2.4x as long (measured: ``MALLOC_TRIM_THRESHOLD_=65536`` on a
10 s mosse run, 715 467 against 28 299 minor faults; docs/bench.md, "Scaling").

``keep_frames_on_heap()`` sets fixed thresholds large enough for a 1080p RGB frame, so
such buffers are reused from the heap as in a plain process.  It is called at the start
of every Dask task (bench and replay), so it also applies on a cluster started by
someone else; it changes no result, only where the bytes come from.  A worker then
holds up to ``_TRIM`` of freed heap before returning it to the OS: a bounded price for
tasks whose frames are a few MB each.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import sys

_M_TRIM_THRESHOLD = -1  # glibc malloc.h
_M_MMAP_THRESHOLD = -3
#: glibc's largest mmap threshold on 64-bit (DEFAULT_MMAP_THRESHOLD_MAX): above a 1080p frame
_MMAP = 32 * 1024 * 1024
_TRIM = 2 * _MMAP  # what the dynamic rule would settle on for that threshold

_done = False


def keep_frames_on_heap() -> bool:
    """Set the thresholds once per process; False where there is no glibc (nothing done)."""
    global _done
    if _done:
        return True
    if not sys.platform.startswith("linux"):
        return False
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6")
        mallopt = libc.mallopt
    except (OSError, AttributeError):  # musl has no mallopt: its malloc has no such rule
        return False
    mallopt.argtypes = [ctypes.c_int, ctypes.c_int]
    mallopt.restype = ctypes.c_int
    ok = mallopt(_M_MMAP_THRESHOLD, _MMAP) == 1 and mallopt(_M_TRIM_THRESHOLD, _TRIM) == 1
    _done = ok
    return ok
