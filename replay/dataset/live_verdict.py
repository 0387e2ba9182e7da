"""The verdict of a recorded (live or bench) run, from what the recording holds.

The dataset index judges the run that was recorded, not a replay of it: the boxes are the
recorded ``/lock/track`` ones, the stop is the recorded ``track_lost`` (what really ended
the lock, under whichever lost-track policy it ran), a ``coast`` pause is the recorded
``track_coast`` .. ``track_resume``, and with the simulator's ``/sim/truth`` each lock
segment is laid out as the bench's frame rows and judged by the bench's own
``replay.verdict.judge_frames`` (the held box, the truth rules, the true displacement from
the lock pose), so a bench recording indexed gets the verdict its bench row has
(tests/dataset/test_live_verdict.py).  A frame's own step happens after it is judged, so
the stop frame and the resume frame are judged on the box held when they arrived.
"""

from __future__ import annotations

import json
import math
from typing import Any

import numpy as np
import pandas as pd

from lockctl.core.lock_state import LockState
from lockctl.geometry import Box
from replay.segments import Segment
from replay.source import SessionLog
from replay.verdict import Verdict, judge_frames

NAN4 = (math.nan,) * 4


def _reason(detail: str) -> str:
    try:
        got = json.loads(detail or "{}")
    except ValueError:
        return ""
    return str(got.get("reason", "")) if isinstance(got, dict) else ""


def _box(values: Any) -> tuple[float, float, float, float]:
    b = Box(*(float(v) for v in values))
    return tuple(b) if b.is_valid() else NAN4  # type: ignore[return-value]


def live_verdict(
    log: SessionLog, obj: str, judged_stop: tuple[int, str] | None = None
) -> Verdict | None:
    """The recorded run's truth verdict (module doc); None without ``/sim/truth``.
    ``judged_stop``: the first stop the live detector gives on the recorded boxes, taken
    as the stop of a recording that has no ``track_lost`` event under the ``stop`` policy
    (one written by other software than rovlock's engine); under ``coast`` and ``trust``
    the detector's reasons do not all stop, so only the recorded event is the stop.  Each
    lock segment is judged by the bench's ``judge_frames``; of several, the first to fail
    gives the verdict."""
    if not log.truth or not log.segments:
        return None
    lost = [(e.frame_seq, _reason(e.detail)) for e in log.events if e.kind == "track_lost"]
    trk = log.metadata.get("tracker") or {}
    policy = trk.get("policy", "stop") if isinstance(trk, dict) else "stop"
    if not lost and judged_stop is not None and policy == "stop":
        lost = [judged_stop]
    coast = sorted(e.frame_seq for e in log.events if e.kind == "track_coast")
    resume = sorted(e.frame_seq for e in log.events if e.kind == "track_resume")
    verdicts = []
    for seg in log.segments:
        frames = _segment_frames(log, seg, coast, resume)
        if frames is None:
            continue
        seqs = set(frames["frame_seq"].iloc[1:])
        stop = min((s for s in lost if s[0] in seqs), default=None)
        paused = next((c for c in coast if c in seqs), None)
        verdicts.append(judge_frames(frames, tuple(seg.roi), stop, paused, obj).verdict)
    if not verdicts:
        return None
    return next((v for v in verdicts if v.system_fail), verdicts[0])


def _segment_frames(
    log: SessionLog, seg: Segment, coast: list[int], resume: list[int]
) -> pd.DataFrame | None:
    """The segment's frames in the bench's frame-row layout (replay.bench.rows.frame_row):
    the lock frame first, the recorded box on the frames the tracker processed, the state
    LOCKED up to its ``track_lost`` frame (a frame is judged before its own step), the
    ``coast`` pauses, the truth and the true displacement from the lock."""
    lock_truth = log.truth.get(seg.start_seq)
    if lock_truth is None:
        return None
    seqs = [seg.start_seq] + [
        q for q in sorted(log.truth) if seg.contains(q, log.truth[q].stamp_ns)
    ]
    if len(seqs) < 2:
        return None
    lost_at = min(
        (e.frame_seq for e in log.events if e.kind == "track_lost" and e.frame_seq in seqs),
        default=None,
    )
    pauses = _pauses(coast, resume)
    rows = []
    for q in seqs:
        tr, track = log.truth[q], log.tracks.get(q)
        box = _box(track.raw_box) if track is not None and q != seg.start_seq else NAN4
        rows.append(
            {
                "frame_seq": q,
                "stamp_ns": tr.stamp_ns,
                **dict(zip(("x", "y", "w", "h"), box, strict=True)),
                **dict(
                    zip(("truth_x", "truth_y", "truth_w", "truth_h"), _box(tr.box), strict=True)
                ),
                "truth_visible": bool(tr.visible),
                "state": LockState.LOCKED if lost_at is None or q <= lost_at else LockState.LOST,
                "coasting": any(c < q <= r for c, r in pauses),
            }
        )
    frames = pd.DataFrame(rows)
    frames["true_position_error_m"] = log.displacement_m(
        frames["frame_seq"].to_numpy(np.int64), np.full(len(frames), seg.start_seq, np.int64)
    )
    return frames


def _pauses(coast: list[int], resume: list[int]) -> list[tuple[int, float]]:
    """(first paused frame, the frame it resumed on or inf) for each ``coast`` pause."""
    out: list[tuple[int, float]] = []
    for c in coast:
        r = next((r for r in resume if r > c), math.inf)
        out.append((c, r))
    return out
