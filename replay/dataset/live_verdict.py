"""The verdict of a recorded (live or bench) run, from what the recording holds.

The dataset index judges the run that was recorded, not a replay of it: the boxes are the
recorded ``/lock/track`` ones, the stop is the recorded ``track_lost`` (what really ended
the lock, under whichever lost-track policy it ran), a ``coast`` pause is the recorded
``track_coast`` .. ``track_resume``, and with the simulator's ``/sim/truth`` the verdict
is ``replay.verdict.truth_verdict`` over the frames after each lock frame, the vehicle's
true displacement from its lock pose included: the same rule, on the same quantities, as
the bench's ``replay.bench.rows.run_summary``, so a bench recording indexed gets the
verdict its bench row has (tests/dataset/test_live_verdict.py).

The held box at a frame is the newest recorded box (the lock's ROI before the first
update), none once the lock was stopped or while it coasts, as the bench holds it
(``held_boxes``): a frame's own step happens after it is judged, so the stop frame and
the resume frame are judged on the box held when they arrived.
"""

from __future__ import annotations

import json
import math
from typing import Any

import numpy as np

from lockctl.geometry import Box
from replay import metrics as M
from replay.source import SessionLog
from replay.verdict import Verdict, displacement_bound_m, stop_at, truth_verdict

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
    the detector's reasons do not all stop, so only the recorded event is the stop."""
    if not log.truth or not log.segments:
        return None
    lost = [(e.frame_seq, _reason(e.detail)) for e in log.events if e.kind == "track_lost"]
    trk = log.metadata.get("tracker") or {}
    policy = trk.get("policy", "stop") if isinstance(trk, dict) else "stop"
    if not lost and judged_stop is not None and policy == "stop":
        lost = [judged_stop]
    first_lost = min(lost) if lost else None
    coast = sorted(e.frame_seq for e in log.events if e.kind == "track_coast")
    resume = sorted(e.frame_seq for e in log.events if e.kind == "track_resume")
    seqs: list[int] = []
    stamps: list[int] = []
    visible: list[bool] = []
    held: list[tuple[float, float, float, float]] = []
    truth: list[tuple[float, float, float, float]] = []
    locks: list[int] = []
    for seg in log.segments:
        box = _box(seg.roi)
        for seq in sorted(log.truth):
            tr = log.truth[seq]
            if not seg.contains(seq, tr.stamp_ns):
                continue
            after_stop = first_lost is not None and seq > first_lost[0]
            paused = any(c < seq <= r for c, r in _pauses(coast, resume))
            seqs.append(seq)
            stamps.append(tr.stamp_ns)
            visible.append(bool(tr.visible))
            truth.append(_box(tr.box))
            locks.append(seg.start_seq)
            track = log.tracks.get(seq)
            if track is not None:
                box = _box(track.raw_box)
            held.append(NAN4 if after_stop or paused else box)
    if not seqs:
        return None
    t = np.asarray(truth, float)
    iou = M.iou(np.asarray(held, float), t)
    seq_arr = np.asarray(seqs, np.int64)
    stop = None
    if first_lost is not None:
        tracks = [log.tracks.get(q) for q in seqs]
        raw = np.array([_box(k.raw_box) if k is not None else NAN4 for k in tracks], float)
        stop = stop_at(*first_lost, seq_arr, raw, t, np.asarray(visible, bool))
    moved = log.displacement_m(seq_arr, np.asarray(locks, np.int64))
    return truth_verdict(
        seq_arr,
        np.asarray(stamps, np.int64),
        np.asarray(visible, bool),
        iou,
        stop,
        moved,
        displacement_bound_m(obj),
        coast[0] if coast else None,
    )


def _pauses(coast: list[int], resume: list[int]) -> list[tuple[int, float]]:
    """(first paused frame, the frame it resumed on or inf) for each ``coast`` pause."""
    out: list[tuple[int, float]] = []
    for c in coast:
        r = next((r for r in resume if r > c), math.inf)
        out.append((c, r))
    return out
