"""Replay's dx, dy, ds against the reference LockCore used live (lock_start ref_box)."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

from recorder.read.reader import open_recording
from replay.runner import Job, run_job


@pytest.mark.parametrize("tracker", ["mosse", "kcf", "csrt"])
def test_recorded_tracker_reproduces_the_live_deviations(
    recording: Callable[..., Path], tracker: str
) -> None:
    path = recording(tracker)
    with open_recording(path) as rec:
        live = {r.frame_seq: (r.dx, r.dy, r.ds) for r in rec.records(["/lock/deviation"])}
    df = run_job(Job(str(path), "recorded", "recorded")).frames
    proc = df[df["processed"] & df["frame_seq"].isin(list(live))]
    assert len(proc) == len(live) > 0
    got = proc[["dx", "dy", "ds"]].to_numpy()
    want = np.array([live[int(s)] for s in proc["frame_seq"]])
    assert np.array_equal(got, want)
