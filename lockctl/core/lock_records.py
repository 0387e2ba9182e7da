"""The records a lock writes (``recorder.records``), built in one place for LockCore.

``/lock/track`` (what the tracker reported and whether the failure check passed),
``/lock/deviation`` (dX, dY, dS, dYaw and the reference they were taken against),
``/lock/command`` (the MANUAL_CONTROL sent, the PI terms and the lock's state) and
``/lock/event`` (``event``: lock_start, track_lost, lock_stop, estop, ...).  Boxes and
per-axis values become the plain 4-tuples of floats the records take.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from typing import Any

from lockctl.core.control import NEUTRAL, ManualControl
from lockctl.core.deviation import Deviation
from lockctl.core.lock_state import LockState
from lockctl.geometry import Box
from recorder.records import CommandRecord, DeviationRecord, EventRecord, ImuRecord, TrackRecord

_ZERO4 = (0.0, 0.0, 0.0, 0.0)
_NOSAT = (False, False, False, False)


def event(stamp_ns: int, kind: str, frame_seq: int = -1, **detail: Any) -> EventRecord:
    return EventRecord(stamp_ns, kind, frame_seq, json.dumps(detail, sort_keys=True, default=str))


def b4(v: Sequence[float]) -> tuple[float, float, float, float]:
    """A box (or a per-axis quadruple) as the plain 4-tuple of floats the records take."""
    return (float(v[0]), float(v[1]), float(v[2]), float(v[3]))


def track_record(
    stamp: int,
    seq: int,
    tracker: str,
    tracker_ok: bool,
    failure: str,
    used: Box,
    raw: Box,
    update_ns: int,
) -> TrackRecord:
    """``ok`` is that the failure check passed (``failure`` is "")."""
    ok = failure == ""
    return TrackRecord(
        stamp, seq, tracker, bool(tracker_ok), ok, failure, b4(used), b4(raw), int(update_ns)
    )


def deviation_record(
    stamp: int,
    seq: int,
    ref: Box,
    used: Box,
    dev: Deviation,
    yaw: float,
    ref_yaw: float,
    attitude: ImuRecord | None,
) -> DeviationRecord:
    return DeviationRecord(
        stamp,
        seq,
        b4(ref),
        b4(used),
        dev.dx,
        dev.dy,
        dev.ds,
        yaw,
        ref_yaw,
        dev.dyaw,
        attitude.stamp_ns if attitude is not None else 0,
    )


def command_record(
    stamp: int,
    seq: int,
    state: LockState,
    cmd: ManualControl = NEUTRAL,
    p: Sequence[float] = _ZERO4,
    i: Sequence[float] = _ZERO4,
    sat: Sequence[bool] = _NOSAT,
) -> CommandRecord:
    """The command sent on frame ``seq`` (neutral, no PI terms, by default)."""
    neutral = tuple(cmd) == tuple(NEUTRAL)
    return CommandRecord(
        stamp,
        seq,
        int(cmd[0]),
        int(cmd[1]),
        int(cmd[2]),
        int(cmd[3]),
        b4(p),
        b4(i),
        (bool(sat[0]), bool(sat[1]), bool(sat[2]), bool(sat[3])),
        LockState(state).value,  # the plain string, as recorded before the enum
        neutral,
    )
