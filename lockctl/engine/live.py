"""The live data flow, top to bottom: a camera frame becomes a MANUAL_CONTROL and records.

::

    camera ──► VideoPump.run (thread rovlock-video)
                 │ source.read()            receive + decode
                 ├─► Mailbox.post(frame)    newest decoded frame, one slot (first: the
                 │                          command must not wait for the recording)
                 └─► LiveRecorder.frame()   every frame, from the last keyframe on
               Mailbox.take() ◄── ControlLoop.run (thread rovlock-control)
                 └─► ControlLoop._step(frame)
                       ├─► LockCore.step()       tracker, failure check, deviation, PI
                       ├─► Thruster.send()       MANUAL_CONTROL out at once (link thread
                       │                         repeats it at 25 Hz, neutral on its own
                       │                         if it is not refreshed)
                       └─► LiveRecorder.submit_all()  /lock/track, deviation, command

Watchdog.run (thread rovlock-watchdog, every 20 ms): link lost / video stalled / disk
-> neutral, on its own thread so that no tracker can hold it up.

The link's reader thread adds ATTITUDE (to :class:`Attitudes` and the recording) and
raw MAVLink (to the recording); the writer's own thread writes the file.
"""

from __future__ import annotations

import threading
from collections.abc import Callable

from lockctl.core.lock_core import LockCore, StepOutput
from lockctl.core.lock_state import LockState
from lockctl.engine.alerts import Alert, Alerts
from lockctl.engine.plumbing import Attitudes, Mailbox, Stats, Thruster
from lockctl.engine.recording import LiveRecorder
from lockctl.engine.tuning import realtime_priority
from lockctl.engine.watchdog import Watchdog
from lockctl.errors import LockctlError
from lockctl.video.frames import VideoFrame
from lockctl.video.protocol import VideoSource

WATCHDOG_S = 0.02  # the control loop looks at ``stop`` at least this often


class VideoPump:
    """source -> mailbox -> recorder.  Owns the VIDEO ERROR alert: raised when a read
    fails, cleared by the next decoded frame."""

    def __init__(
        self,
        *,
        mailbox: Mailbox,
        recorder: LiveRecorder,
        alerts: Alerts,
        stats: Stats,
        stop: threading.Event,
    ) -> None:
        self._mailbox, self._recorder, self._alerts = mailbox, recorder, alerts
        self._stats, self._stop = stats, stop

    def run(self, source: VideoSource) -> None:
        while not self._stop.is_set():
            try:
                vf = source.read(0.1)
            except Exception as exc:  # noqa: BLE001 - shown; a stall then means neutral
                self._alerts.raise_(Alert.VIDEO_ERROR, str(exc))
                self._stop.wait(0.05)
                continue
            if vf is None:
                continue
            self._stats.frames += 1
            if vf.frame_bgr is not None:
                self._mailbox.post(vf)  # the control loop first
                self._alerts.clear(Alert.VIDEO_ERROR)
            self._recorder.frame(vf)


class ControlLoop:
    """mailbox -> LockCore -> link.  Owns the TRACK LOST and ENGINE ERROR alerts: raised
    by a failed or broken step, cleared by the next lock (``on_lock``)."""

    def __init__(
        self,
        *,
        core: LockCore,
        core_lock: threading.RLock,
        mailbox: Mailbox,
        thruster: Thruster,
        watchdog: Watchdog,
        recorder: LiveRecorder,
        attitudes: Attitudes,
        alerts: Alerts,
        stats: Stats,
        stop: threading.Event,
        clock: Callable[[], int],
        mono: Callable[[], int],
        realtime: bool = True,
    ) -> None:
        self._core, self._core_lock = core, core_lock
        self._mailbox, self._thruster, self._watchdog = mailbox, thruster, watchdog
        self._recorder, self._attitudes, self._alerts = recorder, attitudes, alerts
        self._stats, self._stop, self._clock, self._mono = stats, stop, clock, mono
        self.stepping: VideoFrame | None = None  # the frame being stepped (the oracle's)
        self.on_step: Callable[[VideoFrame, StepOutput], None] | None = None
        self._want_realtime = realtime  # EngineConfig.realtime (and ROVLOCK_RT)
        self.realtime = False  # the control thread got SCHED_FIFO

    def run(self) -> None:
        self.realtime = self._want_realtime and realtime_priority(self._core)
        while not self._stop.is_set():
            vf = self._mailbox.take(WATCHDOG_S)
            try:
                if vf is not None:
                    self._step(vf)
            except BaseException as exc:  # noqa: BLE001 - SystemExit too: the loop goes on
                try:
                    self._error(exc, vf)
                except BaseException:  # noqa: BLE001 - neutral was sent first; keep looping
                    self._thruster.neutral()

    def _step(self, vf: VideoFrame) -> None:
        with self._core_lock:
            if self._core.state != LockState.LOCKED:
                return
            if vf.seq <= self._core.lock_seq:
                # taken from the mailbox before a lock on it (or on a newer frame) got the
                # core lock: the tracker was initialised there, so stepping on it would
                # update it on its own init frame (or the past), which replay cannot redo
                return
            self.stepping = vf
            out = self._core.step(vf, self._attitudes.for_frame(vf), self._clock())
            if out.state == LockState.LOCKED:
                sent = self._thruster.send(out.command)
            else:
                sent = self._thruster.neutral()
            self._stats.step(vf.arrival_ns, sent, out.update_ns, self._mono())
            self._recorder.emit(out)
            if out.failure:
                self._alerts.raise_(Alert.TRACK_LOST)
        if self.on_step is not None:
            self.on_step(vf, out)
        self._stats.busy_until = self._mono()

    def _error(self, exc: BaseException, vf: VideoFrame | None) -> None:
        """Anything unexpected in a step (e.g. the camera changed size under the tracker):
        neutral at once, state lost, the error recorded and shown; the loop goes on."""
        self._thruster.neutral()
        text = f"{type(exc).__name__}: {exc}" if not isinstance(exc, LockctlError) else str(exc)
        seq = vf.seq if vf is not None else -1
        with self._core_lock:
            self._recorder.emit(self._core.fail(self._clock(), "error", seq, error=text))
        self._alerts.raise_(Alert.ENGINE_ERROR, text)

    def on_lock(self) -> None:
        """A new lock: the last lock's alerts go; frames that arrived during the tracker's
        init (Boosting trains ~1 s) waited for the lock, not for the engine: counted as
        wait, like the wait for a slow update."""
        self._alerts.clear(Alert.TRACK_LOST)
        self._alerts.clear(Alert.ENGINE_ERROR)
        self._thruster.failsafe = ""  # the operator's new lock: thrust may flow again
        self._stats.busy_until = self._mono()
