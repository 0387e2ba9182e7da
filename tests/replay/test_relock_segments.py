"""Lock segments on a relock: the old segment's lock_stop and the new lock_start share
frame and stamp, and each segment still gets its own frames."""

from __future__ import annotations

import json

from recorder import records as R
from replay.segments import lock_segments


def _ev(kind: str, seq: int, stamp: int, **detail: object) -> R.EventRecord:
    return R.EventRecord(stamp, kind, seq, json.dumps(detail))


def test_relock_with_equal_stamps_gives_two_full_segments() -> None:
    roi = [100.0, 100.0, 50.0, 40.0]
    events = [
        _ev("lock_start", 10, 1_000, roi=roi, tracker="kcf", ref_yaw=0.0),
        _ev("lock_stop", 50, 5_000, reason="relock"),
        _ev("lock_start", 50, 5_000, roi=roi, tracker="kcf", ref_yaw=0.1),
        _ev("lock_stop", 90, 9_000, reason="operator"),
    ]
    notes: list[str] = []
    segs = lock_segments(events, {}, {}, notes)
    assert [(s.start_seq, s.end_seq, s.end_stamp) for s in segs] == [
        (10, 50, None),
        (50, 91, None),
    ]
    assert notes == []


def test_a_stop_before_its_start_in_the_log_does_not_end_it() -> None:
    roi = [100.0, 100.0, 50.0, 40.0]
    events = [
        _ev("lock_stop", -1, 500, reason="shutdown"),  # a stop of nothing: ignored
        _ev("lock_start", 10, 1_000, roi=roi, tracker="kcf", ref_yaw=0.0),
        _ev("estop", -1, 2_000),
    ]
    segs = lock_segments(events, {}, {}, [])
    assert [(s.start_seq, s.end_seq, s.end_stamp) for s in segs] == [(10, None, 2_000)]
