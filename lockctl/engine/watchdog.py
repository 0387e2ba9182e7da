"""The failsafe watchdog: its own thread (``rovlock-watchdog``), every 20 ms.

It never depends on the tracker's thread: a failsafe that fires while a tracker update
is under way (which holds the core lock) latches neutral at once (``Thruster.failsafe``:
the update's command, when it comes, is not sent) and records the failure as soon as it
gets the core lock.

While locked it fails the lock (neutral, state ``lost``, one event) on the first of: the
link lost (no heartbeat for the link's ``lost_after``), the video stalled (no decoded
frame for ``STALL_NS``), the writer failed.  It owns the LINK LOST, VIDEO STALLED and
OTHER GCS alerts, which follow the condition: shown while it holds, cleared when it ends,
and the ``link_lost`` event: one per loss of the link (the link reports the same loss as
an event of its own, which the engine does not record twice).
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from typing import Any

from lockctl.core.lock_core import MAX_DT_S, LockCore, event
from lockctl.core.lock_state import LockState
from lockctl.engine.alerts import Alert, Alerts
from lockctl.engine.plumbing import Mailbox, Thruster
from lockctl.engine.recording import LiveRecorder
from lockctl.errors import LockctlError
from lockctl.metadata import SafetyTimings
from lockctl.video.frames import VideoFrame

_SEC = 1_000_000_000
STALL_NS = _SEC // 2  # no decoded frame for this long: the video has stalled
PERIOD_S = 0.02  # the watchdog checks this often
LOCK_WAIT_S = 0.05  # how long one check waits for the core lock to record a failsafe


class Watchdog:
    def __init__(
        self,
        *,
        core: LockCore,
        core_lock: threading.RLock,
        thruster: Thruster,
        mailbox: Mailbox,
        recorder: LiveRecorder,
        alerts: Alerts,
        clock: Callable[[], int],
        mono: Callable[[], int],
    ) -> None:
        self._core, self._core_lock = core, core_lock
        self._thruster, self._mailbox, self._recorder = thruster, mailbox, recorder
        self._alerts, self._clock, self._mono = alerts, clock, mono
        self._link_was_ok = False

    def run(self, stop: threading.Event) -> None:
        """Check every ``PERIOD_S`` until ``stop``; nothing ends this thread but ``stop``."""
        while not stop.wait(PERIOD_S):
            try:
                self.check()
            except BaseException as exc:  # noqa: BLE001 - the failsafes must outlive any fault
                self._thruster.neutral()
                self._alerts.raise_(Alert.ENGINE_ERROR, f"watchdog: {type(exc).__name__}: {exc}")

    def check(self) -> None:
        link, now = self._thruster.link, self._mono()
        link_ok = link is not None and link.link_ok()
        last = self._mailbox.last_arrival_ns
        stalled = last == 0 or now - last > STALL_NS
        disk = self._recorder.error()
        lost_now = self._link_was_ok and not link_ok  # the one link_lost event of a loss
        self._link_was_ok = link_ok
        age = link.status().heartbeat_age_s if link is not None and not link_ok else -1.0
        if self._core.state == LockState.LOCKED:
            kind, detail = "", dict[str, Any]()
            if not link_ok:
                kind, detail = "link_lost", {"heartbeat_age_s": age}
            elif stalled:
                kind, detail = "video_stalled", {"age_s": (now - last) / 1e9}
            elif disk is not None:
                kind, detail = "disk_error", {"error": str(disk)}
            if kind:
                self._thruster.failsafe = kind  # neutral from now on, whatever else runs
                self._thruster.neutral()
                if self._core_lock.acquire(timeout=LOCK_WAIT_S):
                    try:
                        self._recorder.emit(self._core.fail(self._clock(), kind, **detail))
                    finally:
                        self._core_lock.release()
                    if kind == "disk_error":
                        self._recorder.finish()
                else:
                    # a tracker update holds the core lock: a plugin's is cancelled (its
                    # frame fails as "timeout", naming this failsafe); the next check or
                    # that step records the end of the lock
                    run = self._core.run
                    if run is not None:
                        run.cancel(f"the {kind} failsafe")
        elif lost_now:  # not locked: no failsafe to act, the loss is still recorded
            self._recorder.submit(event(self._clock(), "link_lost", -1, heartbeat_age_s=age))
        # alerts last: a snapshot that shows one already shows the neutral and the state
        if link_ok:
            self._alerts.clear(Alert.LINK_LOST)
        else:
            self._alerts.raise_(Alert.LINK_LOST)
        if not stalled:
            self._alerts.clear(Alert.VIDEO_STALLED)
        elif last:
            self._alerts.raise_(Alert.VIDEO_STALLED)
        if Alert.OTHER_GCS in self._alerts and link is not None and not link.other_gcs():
            self._alerts.clear(Alert.OTHER_GCS)  # quiet for 5 s
        self._recorder.show_error(disk)

    def timings(self) -> SafetyTimings:
        """The safety timings in force, from what enforces them (for the session record)."""
        link = self._thruster.link
        assert link is not None
        return SafetyTimings(
            max_dt_s=MAX_DT_S,
            manual_control_hz=link.manual_hz,
            command_ttl_s=link.command_ttl_ns / 1e9,
            video_stall_s=STALL_NS / 1e9,
            link_lost_s=link.lost_after_ns / 1e9,
        )

    def lockable_frame(self) -> VideoFrame:
        """The frame to lock on; LockctlError while a failsafe would fail the lock at once
        (no frame yet, the link down, the video stalled)."""
        frame = self._mailbox.latest
        if frame is None or frame.frame_bgr is None:
            msg = "no camera frame yet: cannot lock"
            raise LockctlError(msg)
        link = self._thruster.link
        if link is None or not link.link_ok():
            msg = "the vehicle link is down (no heartbeat): cannot lock"
            raise LockctlError(msg)
        if self._mono() - self._mailbox.last_arrival_ns > STALL_NS:
            msg = "the video has stalled: cannot lock"
            raise LockctlError(msg)
        return frame

    def link_event(self, kind: str, detail: dict[str, Any]) -> None:
        """The link's events: another ground station sending MANUAL_CONTROL is shown."""
        if kind == "info" and "MANUAL_CONTROL" in str(detail.get("warning", "")):
            self._alerts.raise_(Alert.OTHER_GCS)
