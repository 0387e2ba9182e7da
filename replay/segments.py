"""Lock segments: the parts of a recording that one tracker tracked from one box.

A *lock segment* starts at a ``lock_start`` event (its frame is the frame the live
tracker was initialised on, its ``roi`` the operator's box in camera pixels, with
the tracker's parameters, seeds, reference yaw and working size as
``lockctl.core.lock_core.LockCore.lock_detail`` writes them) and runs until the next
``lock_start`` or ``lock_stop``, or the end of the recording.  ``track_lost`` does
not end it: the live tracker stopped there, but the frames go on and another
tracker may well have held the target.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from typing import Any

from lockctl.geometry import Box
from recorder import records as R

#: events after which the operator no longer locks: a segment ends there
END_EVENTS = ("lock_stop", "estop")


@dataclass(frozen=True)
class Segment:
    index: int
    start_seq: int  # the frame the tracker is initialised on
    end_seq: int | None  # first frame after the segment (None: to the end)
    end_stamp: int | None  # a stop without a frame: frames stamped after it are out
    roi: Box  # camera pixels
    tracker: str
    params: dict[str, Any]
    seed: int
    ref_yaw: float
    working_size: tuple[int, int] | None
    #: the deviation reference LockCore used (lock_start ``ref_box``), None in recordings
    #: made before it was recorded (the reference was then the roi)
    ref_box: Box | None = None

    def contains(self, seq: int, stamp_ns: int) -> bool:
        """Whether a frame after the init frame belongs to the segment."""
        return (
            seq > self.start_seq
            and (self.end_seq is None or seq < self.end_seq)
            and (self.end_stamp is None or stamp_ns <= self.end_stamp)
        )


def _detail(ev: R.EventRecord) -> dict[str, Any]:
    try:
        out = json.loads(ev.detail or "{}")
    except ValueError:
        return {}
    return out if isinstance(out, dict) else {}


def _seed(seeds: Any) -> int:
    """The ``seed`` given to ``create_tracker`` from the recorded seeds (cv2_rng = seed)."""
    if isinstance(seeds, dict):
        for key in ("seed", "cv2_rng", "srand"):
            if isinstance(seeds.get(key), int):
                return int(seeds[key])
    return 0


def lock_segments(
    log_events: list[R.EventRecord],
    metadata: dict[str, Any],
    deviations: dict[int, R.DeviationRecord],
    notes: list[str],
) -> list[Segment]:
    """The lock segments of a recording's events, in order; a ``lock_start`` that cannot
    start one is left out with a note in ``notes``."""
    meta_trk = metadata.get("tracker") or {}
    ws = metadata.get("working_size")
    meta_ws = (int(ws["width"]), int(ws["height"])) if isinstance(ws, dict) else None
    # positions in the log, not stamps, order a stop against a start: on a relock the old
    # segment's lock_stop and the new lock_start can share both frame and stamp
    starts: list[tuple[int, R.EventRecord, dict[str, Any]]] = []
    ends: list[tuple[int, R.EventRecord]] = []
    for pos, ev in enumerate(log_events):
        if ev.kind == "lock_start" and ev.frame_seq >= 0:
            starts.append((pos, ev, _detail(ev)))
        elif ev.kind in END_EVENTS:
            ends.append((pos, ev))
    out: list[Segment] = []
    for i, (pos, ev, d) in enumerate(starts):
        roi = d.get("roi") or d.get("box")
        try:
            box = Box(*(float(v) for v in roi))  # type: ignore[union-attr]
        except (TypeError, ValueError):
            notes.append(f"lock_start at frame {ev.frame_seq} has no usable roi: left out")
            continue
        nxt_pos = starts[i + 1][0] if i + 1 < len(starts) else len(log_events)
        nxt = starts[i + 1][1].frame_seq if i + 1 < len(starts) else None
        stops = [e for p, e in ends if pos < p < nxt_pos]
        end, end_stamp = nxt, None
        if stops:
            stop = stops[0]
            if stop.frame_seq >= 0:  # the stop's own frame may still have been processed
                end = stop.frame_seq + 1 if end is None else min(end, stop.frame_seq + 1)
            else:
                end_stamp = stop.stamp_ns
        ref_yaw = d.get("ref_yaw")
        if not isinstance(ref_yaw, int | float):
            first = next((v for k, v in sorted(deviations.items()) if k > ev.frame_seq), None)
            ref_yaw = first.ref_yaw if first is not None else math.nan
        dws = d.get("working_size", meta_ws) if "working_size" in d else meta_ws
        try:
            ref_box = Box(*(float(v) for v in d["ref_box"])) if d.get("ref_box") else None
        except (TypeError, ValueError):
            ref_box = None
        out.append(
            Segment(
                index=len(out),
                start_seq=int(ev.frame_seq),
                end_seq=end,
                end_stamp=end_stamp,
                roi=box,
                tracker=str(d.get("tracker") or meta_trk.get("name") or ""),
                params=dict((d["params"] if "params" in d else meta_trk.get("params")) or {}),
                seed=_seed(d["seeds"] if "seeds" in d else meta_trk.get("seeds")),
                ref_yaw=float(ref_yaw),
                working_size=(int(dws[0]), int(dws[1])) if isinstance(dws, list | tuple) else dws,
                ref_box=ref_box,
            )
        )
    return out
