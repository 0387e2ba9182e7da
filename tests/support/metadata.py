"""Session metadata for the recordings the tests write, built by rovlock's own
``lockctl.metadata.session_metadata`` (what live sessions and the bench write), not by
hand: a change to the metadata reaches the tests' recordings too."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from lockctl.core.control import DEFAULT_GAINS
from lockctl.core.lock_core import MAX_DT_S, LockCore
from lockctl.metadata import SafetyTimings, SessionInfo, VehicleInfo, VideoInfo, session_metadata
from lockctl.trackers.protocol import Tracker
from recorder.naming import parse_name

STARTED_NS = 1_700_000_000_000_000_000


def session_metadata_for(
    name: str,
    *,
    core: LockCore | None = None,
    tracker: Tracker | None = None,
    fmt: str = "jpeg",
    width: int = 320,
    height: int = 240,
    fps: float = 30.0,
    source: str = "the tests",
    simulator: Any = None,
) -> dict[str, Any]:
    """The metadata of a recording named ``name`` (its acquisition: disturbance, object,
    tracker), of a session with ``core`` (default: an unlocked LockCore of the name's
    tracker) describing ``tracker`` (default: the core's)."""
    acq = parse_name(name)
    core = core or LockCore(tracker=acq.tracker, gains=DEFAULT_GAINS)
    info = SessionInfo(
        path=Path(name),
        object=acq.object,
        disturbance=acq.disturbance,
        severity=None,
        core=core,
        gains=core.gains,
        timings=SafetyTimings(MAX_DT_S, fps, None, None, None),
        vehicle=VehicleInfo(url="none", autopilot="none (a test recording)", mode=None),
        video=VideoInfo(source, fmt, width, height, fps),
        started_ns=STARTED_NS,
        host="test",
        simulator=simulator,
        tracker=tracker,
    )
    return session_metadata(info)
