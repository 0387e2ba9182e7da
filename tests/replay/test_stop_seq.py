"""A lock segment ends at the lock_stop's frame seq; a stop without one (older files) by
comparing stamps.  The engine stamps events with the wall clock, a camera stamps frames
with its own: only the seq says which frame was the last one under the lock."""

from __future__ import annotations

from pathlib import Path

import pytest

from replay.runner import Job, run_job
from replay.source import load_session
from tests.support.make_recording import make_jpeg_session

SECOND = 1_000_000_000


@pytest.mark.parametrize("camera_offset_ns", [0, -5 * SECOND, 5 * SECOND])
def test_the_stop_seq_ends_the_segment_whatever_the_camera_clock(
    tmp_path: Path, camera_offset_ns: int
) -> None:
    path = make_jpeg_session(
        tmp_path / "no-disturb-s-kcf.mcap",
        n=14,
        lock_at=2,
        stop_at=8,
        camera_offset_ns=camera_offset_ns,
    )
    seg = load_session(path).segments[0]
    assert (seg.start_seq, seg.end_seq, seg.end_stamp) == (2, 9, None)
    res = run_job(Job(str(path), "kcf", "every"))
    assert list(res.frames["frame_seq"]) == list(range(3, 9))  # after the init frame, to 8
    assert res.row["processed"] == 6


def test_an_old_stop_without_a_seq_still_ends_by_stamp(tmp_path: Path) -> None:
    path = make_jpeg_session(
        tmp_path / "no-disturb-s-kcf.mcap", n=14, lock_at=2, stop_at=8, stop_seq=False
    )
    seg = load_session(path).segments[0]
    assert seg.end_seq is None and seg.end_stamp is not None
    res = run_job(Job(str(path), "kcf", "every"))
    assert list(res.frames["frame_seq"]) == list(range(3, 9))  # frames stamped by the stop
