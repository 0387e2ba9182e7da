"""The Engine: the operator's actions on a running :class:`~lockctl.engine.runtime.Runtime`.

The runtime (``runtime.py``) builds the collaborators, owns their lifecycle and reports
on them; this subclass adds what the operator does: lock and unlock, e-stop, arm and
disarm, the flight mode, the gains, the tracker and the experiment, marks.  The API the
terminal UI drives is :class:`lockctl.engine.api.EngineAPI` (see docs/engine.md).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace
from typing import Any

from lockctl.core.control import Gains
from lockctl.core.lock_core import event
from lockctl.core.lock_state import LockState
from lockctl.engine.alerts import Alert
from lockctl.engine.config import check_experiment, check_tracker
from lockctl.engine.recording import LiveRecording, open_live_recording
from lockctl.engine.runtime import Runtime
from lockctl.errors import LockctlError
from lockctl.geometry import Box
from lockctl.link.preflight import checks_of
from lockctl.link.preflight import to_json as preflight_json
from lockctl.link.vehicle import VehicleLink
from lockctl.metadata import vehicle_params
from lockctl.video.frames import VideoFrame


class Engine(Runtime):
    """The live session engine (the API the terminal UI drives; see docs/engine.md)."""

    # -- operator actions -------------------------------------------------------------------
    def start_lock(self, box: Box) -> None:
        """Validate the box on the newest frame, start recording, lock.  No thrust on error."""
        self._need_running()
        with self._core_lock:
            self._recorder.pin()  # before the frame is chosen: its GOP stays until begin
            try:
                self._lock_on(box)
            finally:
                self._recorder.pin(False)

    def _lock_on(self, box: Box) -> None:
        """Under the core lock, with the GOP pinned."""
        frame = self._watchdog.lockable_frame()
        if self._core.state == LockState.LOCKED:
            self._thruster.neutral()
            out = self._core.unlock(self._clock(), reason="relock", frame_seq=frame.seq)
            self._recorder.emit(out)
        self._recorder.finish()
        self._thruster.halted = False  # a new lock is the operator's word to thrust again
        self._control.stepping = frame  # the oracle's picture
        out = self._core.lock(frame, box, self._attitudes.for_frame(frame), self._clock())
        if self._thruster.halted:  # e-stop pressed during the tracker's init (Boosting: ~1 s)
            self._core.estop(self._clock())
            self._thruster.neutral()
            msg = "e-stop pressed while locking: not locked"
            raise LockctlError(msg)
        try:
            rec = self._start_recording(frame)
        except LockctlError:
            self._core.unlock(self._clock(), reason="recording failed")
            self._thruster.neutral()
            raise
        first = (self._bridge.camera_info(frame),) if self._bridge is not None else ()
        self._recorder.begin(rec, *first)
        self._recorder.emit(out)
        self._control.on_lock()

    def _start_recording(self, frame: VideoFrame) -> LiveRecording:
        link, source = self.link, self.source
        assert link is not None and source is not None
        return open_live_recording(
            self.config,
            self._core,
            frame,
            timings=self._watchdog.timings(),
            video_source=source.describe,
            mode=link.status().mode,
            params=vehicle_params(self.params, link.pilot_gain),
            preflight=preflight_json(checks_of(self.preflight)),
            sim_config=self.sim.config if self.sim is not None else None,
            clock=self._clock,
            receive=source.metadata,  # RTP: jitter window, policy, counters
        )

    def stop_lock(self, reason: str = "operator") -> None:
        """Neutral, state idle, recording finished.  ``reason`` goes into the lock_stop
        event (``planned``: a campaign's lock at its planned duration)."""
        self._thruster.neutral()
        self._thruster.failsafe = "stop"  # an update under way sends no command after this
        with self.core_held("stop"):
            self._thruster.neutral()
            out = self._core.unlock(self._clock(), reason=reason, frame_seq=self._last_seq())
            self._recorder.emit(out)
        self._recorder.finish()

    def vehicle_lost(self, text: str) -> None:
        """The vehicle (or the simulator's process) went away: neutral, an ``error`` event
        with ``text`` in the recording, and the lock_stop at close says ``vehicle_lost``."""
        self._thruster.neutral()
        with self._core_lock:
            seq = self._last_seq()
            locked = self._core.state == LockState.LOCKED
            self._recorder.emit(self._core.fail(self._clock(), "error", seq, error=text))
            if not locked:  # fail() records only a running lock's end
                self._recorder.submit(event(self._clock(), "error", seq, error=text))
            self._stop_reason = "vehicle_lost"
        self._alerts.raise_(Alert.ENGINE_ERROR, text)

    def estop(self) -> None:
        """Neutral + disarm; always works, also while a slow tracker update runs."""
        self._thruster.halted = True  # the control thread sends nothing but neutral from now on
        self._thruster.neutral()
        with self.core_held("e-stop"):
            self._recorder.emit(self._core.estop(self._clock(), frame_seq=self._last_seq()))
        self._thruster.neutral()
        if self.link is not None:
            try:
                self._disarm(timeout_s=2.0)
            except LockctlError as exc:
                self._alerts.raise_(Alert.DISARM_FAILED, str(exc))
        self._recorder.finish()
        # halted stays set: nothing but neutral until the operator locks again

    def _disarm(self, *, timeout_s: float = 3.0) -> None:
        """The one way the engine disarms; owns DISARM FAILED (cleared once one works)."""
        assert self.link is not None
        self.link.disarm(timeout_s=timeout_s)
        self._alerts.clear(Alert.DISARM_FAILED)

    def end_armed(self) -> None:
        """The end of a session that armed the vehicle: nothing but neutral from now on
        (sent first), then disarm (recorded); LockctlError when the vehicle refuses."""
        self._need_running()
        self._thruster.halted = True
        self._thruster.neutral()
        self.disarm()

    def arm(self) -> None:
        self._vehicle_action("arm", lambda lk: lk.arm())

    def disarm(self) -> None:
        self._vehicle_action("disarm", lambda lk: self._disarm())

    def set_mode(self, name: str) -> None:
        self._vehicle_action("mode", lambda lk: lk.set_mode(name), mode=name)

    def _vehicle_action(self, kind: str, fn: Callable[[VehicleLink], None], **detail: Any) -> None:
        self._need_running()
        assert self.link is not None
        fn(self.link)
        self._recorder.submit(event(self._clock(), kind, -1, **detail))

    def set_gains(self, gains: Gains) -> None:
        with self._core_lock:
            self.config = replace(self.config, gains=gains)
            self._recorder.submit(self._core.set_gains(gains, self._clock()))

    def set_tracker(self, name: str) -> None:
        check_tracker(name, self.config.vehicle)
        with self._core_lock:
            self._core.set_tracker(name)
            self.config = replace(self.config, tracker=name)

    def set_experiment(self, *, object: str, disturbance: str) -> None:
        with self._core_lock:
            if self._core.state == LockState.LOCKED:
                msg = "change the experiment only while not locked"
                raise LockctlError(msg)
            check_experiment(disturbance, object, self.config.tracker)
            if self.sim is not None and object != self.config.object:
                msg = (
                    f"the simulator's scene is fixed at start (object {self.config.object}):"
                    " restart it to change the object"
                )
                raise LockctlError(msg)
            if self.sim is not None and disturbance != self.config.disturbance:
                self.sim.set_disturbance(disturbance)
            self.config = replace(self.config, object=object, disturbance=disturbance)

    def mark(self, text: str, **detail: Any) -> None:
        """A ``mark`` event in the recording: ``text`` and any JSON ``detail`` (a campaign's
        push: ``step``, ``cue_to_key_s``)."""
        self._recorder.submit(event(self._clock(), "mark", self._last_seq(), text=text, **detail))

    def restart_disturbance(self) -> None:
        """With the simulator, its disturbance schedule starts again now (a campaign's
        lock: the pole's pushes then follow the cues, lockctl.disturbance_schedule); no-op
        otherwise."""
        if self.sim is not None:
            self.sim.set_disturbance(self.config.disturbance)

    def truth_box(self) -> Box | None:
        """The simulator's true target box now (None with a real vehicle or out of view)."""
        return self._bridge.truth_box() if self._bridge is not None else None
