"""The operator's alerts: one enum, and a thread-safe set of the alerts showing now.

Each alert has one owner, the collaborator that raises it and clears it:

=================  ==========================  ==========================================
alert              raised by                   cleared by (same owner)
=================  ==========================  ==========================================
TRACK LOST         ControlLoop: a failed step  ControlLoop.on_lock: the next lock
TRACK COASTING     the snapshot, while         (none: it is LockCore.coasting itself,
                   LockCore.coasting           so it cannot outlive the pause)
ENGINE ERROR       ControlLoop: a step raised  ControlLoop.on_lock: the next lock
VIDEO ERROR        VideoPump: read raised      VideoPump: the next frame read
LINK LOST          Watchdog: no heartbeat      Watchdog: heartbeats again
VIDEO STALLED      Watchdog: no frame 0.5 s    Watchdog: frames again
OTHER GCS ...      Watchdog (the link's event) Watchdog: the other GCS quiet for 5 s
DISK ERROR         LiveRecorder: writer error  LiveRecorder: the next recording opened
DISARM FAILED      Engine: e-stop's disarm     Engine: a later disarm that succeeds
=================  ==========================  ==========================================
"""

from __future__ import annotations

import threading
from enum import StrEnum


class Alert(StrEnum):
    """The value is the banner's heading (the TUI's hints are keyed by it)."""

    TRACK_LOST = "TRACK LOST"
    TRACK_COASTING = "TRACK COASTING"
    ENGINE_ERROR = "ENGINE ERROR"
    VIDEO_ERROR = "VIDEO ERROR"
    LINK_LOST = "LINK LOST"
    VIDEO_STALLED = "VIDEO STALLED"
    OTHER_GCS = "OTHER GCS SENDS MANUAL_CONTROL"
    DISK_ERROR = "DISK ERROR"
    DISARM_FAILED = "DISARM FAILED"


class Alerts:
    """The alerts showing, oldest first, each with its text (``HEADING`` or ``HEADING: detail``)."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._shown: dict[Alert, str] = {}

    def raise_(self, alert: Alert, detail: str = "") -> None:
        text = f"{alert.value}: {detail}" if detail else alert.value
        with self._lock:
            self._shown[alert] = text

    def clear(self, alert: Alert) -> None:
        with self._lock:
            self._shown.pop(alert, None)

    def __contains__(self, alert: object) -> bool:
        return alert in self._shown

    def texts(self) -> tuple[str, ...]:
        with self._lock:
            return tuple(self._shown.values())
