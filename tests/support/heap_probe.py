"""The page-fault probe of tests/replay/test_worker_heap.py, run in a fresh interpreter and
in a real Dask worker (so it lives in an importable module, not in the test)."""

from __future__ import annotations

import os


def probe_in_task(fix: bool) -> tuple[str | None, int]:
    """60 frames of 640x480 RGB as float32 (3.7 MB each) allocated, touched and freed in
    turn: (this process's MALLOC_TRIM_THRESHOLD_, the minor page faults they cost)."""
    import resource

    import numpy as np

    from replay.worker_heap import keep_frames_on_heap

    if fix:
        assert keep_frames_on_heap()
    np.ones((480, 640, 3), np.float32)
    before = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
    for _ in range(60):
        a = np.ones((480, 640, 3), np.float32)
        a *= 2.0
        del a
    faults = resource.getrusage(resource.RUSAGE_SELF).ru_minflt - before
    return os.environ.get("MALLOC_TRIM_THRESHOLD_"), faults
