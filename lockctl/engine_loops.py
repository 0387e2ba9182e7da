"""The engine's threads and callbacks (a mixin of :class:`lockctl.engine.Engine`).

- ``_video_loop`` (thread ``rovlock-video``): receive and decode; the newest frame goes to the
  one-slot mailbox first (recording must not delay a command), then every frame, from the
  last keyframe on, to the writer;
- ``_control_loop`` (thread ``rovlock-control``): the newest frame through the LockCore
  step and its MANUAL_CONTROL out at once, then the failsafe watchdog every 20 ms;
- the link's callbacks (raw MAVLink and ATTITUDE to the recording, link events).

The attributes are the Engine's (declared here for the type checker).
"""

from __future__ import annotations

import os
import threading
from collections import deque
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

from lockctl.control import NEUTRAL
from lockctl.errors import LockctlError
from lockctl.link import VehicleLink
from lockctl.session import LockCore, StepOutput, event, pick_attitude
from lockctl.video import VideoFrame
from recorder.records import EventRecord, FrameRecord, ImuRecord, MavlinkRecord

if TYPE_CHECKING:
    from lockctl.engine_rec import Recording

_SEC = 1_000_000_000
STALL_NS = _SEC // 2
GOP_LIMIT = 600  # frames kept since the last keyframe (20 s at 30 fps)
ALERT_TRACK, ALERT_LINK, ALERT_VIDEO = "TRACK LOST", "LINK LOST", "VIDEO STALLED"
ALERT_GCS = "OTHER GCS SENDS MANUAL_CONTROL"


def _set_fifo(on: bool) -> bool:
    """SCHED_FIFO (on) or SCHED_OTHER for the calling thread; False when not permitted."""
    try:
        if on:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(10))
        else:
            os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))
    except (AttributeError, OSError):
        return False
    return True


def _realtime_priority(core: LockCore) -> bool:
    """Run the control thread SCHED_FIFO while it waits for a frame and while it turns the
    tracker's answer into a command, as real-time controllers do: on a busy machine the
    frame's command is then not queued behind other processes (measured: added latency
    p99 11 ms -> 1.6 ms, bench/bench_engine.py).  The tracker's CPU-bound update runs at
    normal priority (dropped and taken back around it, two syscalls), so a slow tracker
    cannot starve the video thread or the machine.  Needs root or CAP_SYS_NICE and two
    cores; otherwise nothing changes.  ROVLOCK_RT=0 turns it off."""
    if os.environ.get("ROVLOCK_RT", "1") == "0" or (os.cpu_count() or 1) < 2:
        return False
    if not _set_fifo(True):
        return False
    def normal() -> None:
        _set_fifo(False)

    def fifo() -> None:
        _set_fifo(True)

    core.around_update = (normal, fifo)
    return True


class EngineLoops:
    realtime = False  # the control thread got SCHED_FIFO
    _alerts: dict[str, str]
    _atts: deque[ImuRecord]
    _clock: Callable[[], int]
    _mono: Callable[[], int]
    _core: LockCore
    _core_lock: threading.RLock
    _gop: list[VideoFrame]
    _halt: bool
    _last_frame_mono: int
    _last_out: StepOutput | None
    _last_rec: Recording | None
    _latest: VideoFrame | None
    _mail: threading.Condition
    _newest: VideoFrame | None
    _rec: Recording | None
    _rec_lock: threading.Lock
    _stats: Any
    _stepping: VideoFrame | None
    _stop: threading.Event
    _video_at_lock: dict[str, int]
    link: VehicleLink | None
    on_step: Callable[[VideoFrame, StepOutput], None] | None
    sim: Any
    source: Any
    _last_seq: Callable[[], int]
    video_counters: Callable[[], dict[str, int]]

    # -- threads --------------------------------------------------------------------------
    def _video_loop(self) -> None:
        src = self.source
        while not self._stop.is_set():
            try:
                vf = src.read(0.1)
            except Exception as exc:  # noqa: BLE001 - shown; a stall then means neutral
                self._alerts["VIDEO"] = f"VIDEO ERROR: {exc}"
                self._stop.wait(0.05)
                continue
            if vf is None:
                continue
            self._stats.frames += 1
            if vf.frame_bgr is not None:
                # the control loop first: recording this frame must not delay its command
                self._last_frame_mono = vf.arrival_ns
                self._latest = vf
                with self._mail:
                    self._newest = vf
                    self._mail.notify_all()
            with self._rec_lock:
                if vf.keyframe:
                    self._gop = [vf]
                elif self._gop and len(self._gop) < GOP_LIMIT:
                    self._gop.append(vf)
                rec = self._rec
                if rec is not None:
                    self._submit_frame(rec, vf)

    def _control_loop(self) -> None:
        self.realtime = _realtime_priority(self._core)
        while not self._stop.is_set():
            with self._mail:
                if self._newest is None:
                    self._mail.wait(0.02)
                vf, self._newest = self._newest, None
            try:
                self._watchdog()
                if vf is not None:
                    self._process(vf)
            except Exception as exc:  # noqa: BLE001 - the loop must survive to keep neutral
                self._engine_error(exc, vf)

    def _engine_error(self, exc: Exception, vf: VideoFrame | None) -> None:
        """Anything unexpected in a step (e.g. the camera changed size under the tracker):
        neutral at once, state lost, the error shown and recorded; the loop goes on."""
        self._send_neutral()
        text = f"{type(exc).__name__}: {exc}" if not isinstance(exc, LockctlError) else str(exc)
        self._alerts["ENGINE"] = f"ENGINE ERROR: {text}"
        seq = vf.seq if vf is not None else -1
        with self._core_lock:
            self._emit(self._core.fail(self._clock(), "error", seq, error=text))

    def _process(self, vf: VideoFrame) -> None:
        with self._core_lock:
            if self._core.state != "locked":
                return
            self._stepping = vf
            out = self._core.step(vf, self._attitude_for(vf), self._clock())
            if out.state == "locked" and not self._halt:
                assert self.link is not None
                sent = self.link.send_manual(*out.command)
            else:
                sent = self._send_neutral()
                if out.failure:
                    self._alerts[ALERT_TRACK] = ALERT_TRACK
            st = self._stats
            total = sent - vf.arrival_ns
            wait = max(0, st.busy_until - vf.arrival_ns)
            st.timings.append((total, out.update_ns, wait, total - out.update_ns - wait))
            self._stats.processed.append(self._mono())
            self._stats.steps += 1
            self._emit(out)
            self._last_out = out
        if self.on_step is not None:
            self.on_step(vf, out)
        st.busy_until = self._mono()

    def _watchdog(self) -> None:
        link, now = self.link, self._mono()
        link_ok = link is not None and link.link_ok()
        stalled = self._last_frame_mono == 0 or now - self._last_frame_mono > STALL_NS
        rec = self._rec
        disk = rec.writer.error if rec is not None else None
        if self._core.state == "locked":
            kind, detail = "", dict[str, Any]()
            if not link_ok:
                age = link.status().heartbeat_age_s if link is not None else -1.0
                kind, detail = "link_lost", {"heartbeat_age_s": age}
            elif stalled:
                kind, detail = "video_stalled", {"age_s": (now - self._last_frame_mono) / 1e9}
            elif disk is not None:
                kind, detail = "disk_error", {"error": str(disk)}
            if kind:
                with self._core_lock:
                    self._send_neutral()
                    self._emit(self._core.fail(self._clock(), kind, **detail))
                if kind == "disk_error":
                    self._finish_recording()
        # alerts last: a snapshot that shows one already shows the neutral and the state
        if link_ok:
            self._alerts.pop(ALERT_LINK, None)
        else:
            self._alerts[ALERT_LINK] = ALERT_LINK
        if not stalled:
            self._alerts.pop(ALERT_VIDEO, None)
        elif self._last_frame_mono:
            self._alerts[ALERT_VIDEO] = ALERT_VIDEO
        if ALERT_GCS in self._alerts and link is not None and not link.other_gcs():
            self._alerts.pop(ALERT_GCS, None)  # quiet for 5 s
        if disk is not None:
            self._alerts["DISK"] = f"DISK ERROR: {disk}"

    # -- callbacks and helpers --------------------------------------------------------------
    def _on_mav(self, rec: MavlinkRecord) -> None:
        r = self._rec
        if r is not None:
            r.submit(rec)

    def _on_attitude(self, att: ImuRecord) -> None:
        self._atts.append(att)
        r = self._rec
        if r is not None:
            r.submit(att)

    def _on_link_event(self, kind: str, detail: dict[str, Any]) -> None:
        if kind == "info" and "MANUAL_CONTROL" in str(detail.get("warning", "")):
            self._alerts[ALERT_GCS] = ALERT_GCS
        self._record(event(self._clock(), kind, -1, **detail))

    def _attitude_for(self, vf: VideoFrame) -> ImuRecord | None:
        return pick_attitude(list(self._atts), vf.stamp_ns)

    def _submit_frame(self, rec: Recording, vf: VideoFrame) -> None:
        """The frame as recorded, its truth, and its damage: a ``video_damage`` event for
        every frame the link damaged (lost data, or decoded from a damaged reference)."""
        rec.submit(self._frame_record(vf))
        self._submit_truth(rec, vf)
        if vf.damage:
            rec.submit(event(vf.stamp_ns, "video_damage", vf.seq, damage=vf.damage,
                             lost_packets=vf.lost_packets))  # fmt: skip

    def _frame_record(self, vf: VideoFrame) -> FrameRecord:
        return FrameRecord(vf.seq, vf.stamp_ns, vf.fmt, vf.data, vf.width, vf.height)

    def _submit_truth(self, rec: Recording, vf: VideoFrame) -> None:
        if self.sim is not None:
            from lockctl.engine_sim import truth_record

            rec.submit(truth_record(self.sim, vf))

    def _emit(self, out: StepOutput) -> None:
        r = self._rec
        if r is not None:
            for record in out.records:
                r.submit(record)

    def _record(self, ev: EventRecord) -> None:
        r = self._rec
        if r is not None:
            r.submit(ev)

    def _send_neutral(self) -> int:
        if self.link is None:
            return self._mono()
        return self.link.send_manual(*NEUTRAL)

    def _finish_recording(self) -> None:
        with self._rec_lock:
            rec, self._rec = self._rec, None
        if rec is None:
            return
        self._last_rec = rec
        now, then = self.video_counters(), self._video_at_lock
        if now:  # what the link did during this recording
            delta = {k: v - then.get(k, 0) for k, v in now.items()}
            rec.submit(event(self._clock(), "video_counters", self._last_seq(), **delta))
        err = rec.finish()
        if err:
            self._alerts["DISK"] = f"DISK ERROR: {err}"
