"""The Engine: builds the collaborators, owns their lifecycle, takes the operator's actions.

The collaborators and the failsafes are listed in the package's docstring
(``lockctl/engine/__init__.py``); the live data flow is drawn in :mod:`lockctl.engine.live`.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from dataclasses import replace
from typing import Any

import numpy as np

from lockctl.control import Gains
from lockctl.engine.alerts import Alert, Alerts
from lockctl.engine.config import (
    EngineConfig,
    EngineSnapshot,
    check_experiment,
    check_tracker,
    validate_config,
)
from lockctl.engine.live import ControlLoop, VideoPump
from lockctl.engine.plumbing import (
    Attitudes,
    FrameSource,
    Mailbox,
    Stats,
    Thruster,
    Timing,
)
from lockctl.engine.recording import (
    LiveRecorder,
    LiveRecording,
    NextName,
    open_live_recording,
)
from lockctl.engine.simbridge import SimBridge, SimProcess, start_sim
from lockctl.engine.tuning import hold_switch_interval, realtime_wanted
from lockctl.engine.watchdog import Watchdog
from lockctl.errors import LockctlError
from lockctl.geometry import Box
from lockctl.link import VehicleLink
from lockctl.lock_state import LockState
from lockctl.metadata import vehicle_params
from lockctl.preflight import Preflight, checks_of, pairs_of
from lockctl.preflight import to_json as preflight_json
from lockctl.session import LockCore, StepOutput, event
from lockctl.video import VideoFrame, open_source
from recorder.records import ImuRecord

_SEC = 1_000_000_000
DEFAULT_VIDEO = "rtp://0.0.0.0:5600"  # BlueOS's camera stream


class Engine:
    """The live session engine (the API the terminal UI drives; see docs/engine.md)."""

    def __init__(
        self,
        config: EngineConfig,
        *,
        clock: Callable[[], int] = time.time_ns,
        monotonic: Callable[[], int] = time.monotonic_ns,
    ) -> None:
        validate_config(config)
        self.config = config
        self._clock, self._mono = clock, monotonic
        self._core = LockCore(
            tracker=config.tracker,
            gains=config.gains,
            tracker_params=config.tracker_params,
            work_size=config.work_size,
            seed=config.seed,
            truth=self._oracle,
        )
        self._core_lock = threading.RLock()
        self._stop = threading.Event()
        self._alerts = Alerts()
        self._stats = Stats()
        self._mailbox = Mailbox()
        self._thruster = Thruster(monotonic)
        self._attitudes = Attitudes()
        self._recorder = LiveRecorder(self._alerts)
        self._watchdog = Watchdog(
            core=self._core,
            core_lock=self._core_lock,
            thruster=self._thruster,
            mailbox=self._mailbox,
            recorder=self._recorder,
            alerts=self._alerts,
            clock=clock,
            mono=monotonic,
        )
        self._pump = VideoPump(
            mailbox=self._mailbox,
            recorder=self._recorder,
            alerts=self._alerts,
            stats=self._stats,
            stop=self._stop,
        )
        self._control = ControlLoop(
            core=self._core,
            core_lock=self._core_lock,
            mailbox=self._mailbox,
            thruster=self._thruster,
            watchdog=self._watchdog,
            recorder=self._recorder,
            attitudes=self._attitudes,
            alerts=self._alerts,
            stats=self._stats,
            stop=self._stop,
            clock=clock,
            mono=monotonic,
            realtime=realtime_wanted(config.realtime),
        )
        self._bridge: SimBridge | None = None
        self._threads: list[threading.Thread] = []
        self._started = self._closed = False
        self._release_switch: Callable[[], None] | None = None
        self._names = NextName(monotonic)
        self.sim: SimProcess | None = None
        self.link: VehicleLink | None = None
        self.source: FrameSource | None = None
        self.params: dict[str, float] = {}
        self.preflight: Preflight | None = None  # the link's checklist (measured at connect)

    # -- lifecycle ------------------------------------------------------------------------
    def start(self, *, link_timeout_s: float = 5.0) -> None:
        """Threads up; neutral MANUAL_CONTROL flows at once.  LockctlError when unreachable."""
        if self._started:
            return
        self._started = True
        # process-wide, released by close() on every path (lockctl/engine/tuning.py)
        if self.config.switch_interval_s is not None:
            self._release_switch = hold_switch_interval(self.config.switch_interval_s)
        try:
            source = self._open_parts(link_timeout_s)
        except BaseException:
            self._closed = False
            self.close()
            raise
        if self._closed:  # close() came from another thread while the parts were opening
            self._close_parts()
            if self._release_switch is not None:
                self._release_switch()  # close() may have run before the hold was taken
            return
        for name, run in (
            ("video", lambda: self._pump.run(source)),
            ("control", self._control.run),
        ):
            t = threading.Thread(target=run, name=f"rovlock-{name}", daemon=True)
            t.start()
            self._threads.append(t)

    def _open_parts(self, link_timeout_s: float) -> FrameSource:
        cfg = self.config
        if cfg.vehicle == "sim":
            key = str(cfg.signing_key) if cfg.signing_key else None
            self.sim, link_url, video_url = start_sim(
                object=cfg.object, seed=cfg.seed, disturbance=cfg.disturbance, signing_key=key
            )
            self._bridge = SimBridge(self.sim)
            self._recorder.truth = self._bridge.truth_record
        else:
            link_url, video_url = cfg.vehicle, DEFAULT_VIDEO
        self.source = source = open_source(cfg.video or video_url)
        self._recorder.counters = self.video_counters
        source.open()
        if self.sim is not None:
            self.sim.start()
        self.link = VehicleLink(
            link_url,
            signing_key=cfg.signing_key,
            on_record=self._recorder.submit,
            on_attitude=self._on_attitude,
            on_event=self._on_link_event,
        )
        self._thruster.link = self.link
        self.link.open(timeout_s=link_timeout_s)
        self.params = self.link.read_params(timeout_s=1.5)
        self.preflight = Preflight(self.link, signing=bool(cfg.signing_key)).measure(self.params)
        return source

    def close(self) -> None:
        """Neutral first, then the recording finished, then everything stopped.  Idempotent."""
        if self._closed:
            return
        self._closed = True
        self._thruster.halted = True
        try:
            if self.link is not None:
                self.link.neutral()
            with self._core_lock:
                out = self._core.unlock(
                    self._clock(), reason="shutdown", frame_seq=self._last_seq()
                )
                self._recorder.emit(out)
                self._core.state = LockState.STOPPED
            self._recorder.finish()
            self._stop.set()
            self._mailbox.wake()
            for t in self._threads:
                t.join(timeout=2.0)
            self._close_parts()
        finally:
            if self._release_switch is not None:
                self._release_switch()  # idempotent; also when a part's close raised

    def _close_parts(self) -> None:
        """Idempotent: the link (neutral again, three times), the video, the simulator."""
        if self.link is not None:
            self.link.close()
        if self.source is not None:
            self.source.close()
        if self.sim is not None:
            self.sim.stop()

    def __enter__(self) -> Engine:
        self.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # -- the link's callbacks (its reader thread) ---------------------------------------------
    def _on_attitude(self, att: ImuRecord) -> None:
        self._attitudes.add(att)
        self._recorder.submit(att)

    def _on_link_event(self, kind: str, detail: dict[str, Any]) -> None:
        self._watchdog.link_event(kind, detail)
        if kind != "link_lost":  # the watchdog records each loss once, with its failsafe
            self._recorder.submit(event(self._clock(), kind, -1, **detail))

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
            receive=getattr(source, "metadata", None),  # RTP: jitter window, policy, counters
        )

    def stop_lock(self) -> None:
        """Neutral, state idle, recording finished."""
        with self._core_lock:
            self._thruster.neutral()
            self._recorder.emit(self._core.unlock(self._clock(), frame_seq=self._last_seq()))
        self._recorder.finish()

    def _last_seq(self) -> int:
        """The newest decoded frame's seq (-1 before any): a stop or e-stop is recorded at
        it, so replay ends the segment at that frame; the wall-clock stamp of the event and
        the camera's frame stamps need not share a clock."""
        latest = self._mailbox.latest
        return latest.seq if latest is not None else -1

    def estop(self) -> None:
        """Neutral + disarm; always works, also while a slow tracker update runs."""
        self._thruster.halted = True  # the control thread sends nothing but neutral from now on
        self._thruster.neutral()
        got = self._core_lock.acquire(timeout=1.0)
        try:
            self._recorder.emit(self._core.estop(self._clock(), frame_seq=self._last_seq()))
        finally:
            if got:
                self._core_lock.release()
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

    def mark(self, text: str) -> None:
        self._recorder.submit(event(self._clock(), "mark", self._last_seq(), text=text))

    def truth_box(self) -> Box | None:
        """The simulator's true target box now (None with a real vehicle or out of view)."""
        return self._bridge.truth_box() if self._bridge is not None else None

    def _oracle(self) -> Box | None:
        """The truth tracker's answer: the true box of the very picture being stepped."""
        return self._bridge.oracle(self._control.stepping) if self._bridge is not None else None

    # -- observation ----------------------------------------------------------------------
    def latest_frame(self) -> tuple[int, np.ndarray] | None:
        f = self._mailbox.latest
        return (f.seq, f.frame_bgr) if f is not None and f.frame_bgr is not None else None

    def snapshot(self) -> EngineSnapshot:
        core, cfg = self._core, self.config
        link = self.link.status() if self.link is not None else None
        rec = self._recorder.shown
        written = rec.writer.stats if rec is not None else None
        now = self._mono()
        # list() copies the deque in one C call, so the control thread's append cannot
        # interleave; a generator over the deque itself raised "deque mutated during iteration"
        fps = float(sum(1 for t in list(self._stats.processed) if now - t < _SEC))
        timings = self._stats.timings
        frame = self._mailbox.latest
        return EngineSnapshot(
            state=core.state,
            vehicle="built-in simulator" if cfg.vehicle == "sim" else cfg.vehicle,
            link_ok=bool(link and link.link_ok),
            armed=bool(link and link.armed),
            mode=link.mode if link else "?",
            yaw=link.yaw if link else float("nan"),
            depth=link.depth if link else float("nan"),
            heartbeat_age_s=link.heartbeat_age_s if link else float("inf"),
            tracker=cfg.tracker,
            processed_fps=fps,
            latency_ms=timings[-1].total_ns / 1e6 if timings else 0.0,
            frame_seq=frame.seq if frame else -1,
            frame_size=(frame.width, frame.height) if frame else (0, 0),
            ref_box=core.ref_box,
            box=core.box,
            deviation=core.deviation,
            command=core.command,
            # while recording its name; else the name the next lock will really use (not the
            # file just finished, whose figures the rec_* fields still show)
            recording=cur.path.name if (cur := self._recorder.current) else self.next_name(),
            rec_duration_s=written.duration_s if written else 0.0,
            rec_bytes=written.bytes if written else 0,
            rec_frames=written.frames if written else 0,
            rec_drops=written.drops if written else 0,
            alerts=self._alerts.texts(),
            object=cfg.object,
            disturbance=cfg.disturbance,
            gains=cfg.gains,
            video_counters=self.video_counters(),
            preflight=pairs_of(self.preflight),
        )

    def video_counters(self) -> dict[str, int]:
        """The receive counters since the source opened (RTP: lockctl.video_rtp.counters)."""
        fn = getattr(self.source, "counters", None)
        return dict(fn()) if fn is not None else {}

    def next_name(self) -> str | None:
        """The file the next lock would record to."""
        cfg, last = self.config, self._recorder.last
        return self._names.get(
            cfg.out_dir,
            cfg.disturbance,
            cfg.object,
            cfg.tracker,
            after=last.path.name if last is not None else "",
        )

    @property
    def state(self) -> str:
        return self._core.state

    @property
    def core(self) -> LockCore:
        return self._core

    @property
    def realtime(self) -> bool:
        """The control thread got SCHED_FIFO."""
        return self._control.realtime

    @property
    def on_step(self) -> Callable[[VideoFrame, StepOutput], None] | None:
        """Called on the control thread after each processed frame (its command is sent)."""
        return self._control.on_step

    @on_step.setter
    def on_step(self, fn: Callable[[VideoFrame, StepOutput], None] | None) -> None:
        self._control.on_step = fn

    @property
    def latencies_ns(self) -> list[int]:
        """Added latency per processed frame: frame available -> MANUAL_CONTROL sent, minus
        the tracker's own update and minus any wait for the previous update to finish."""
        return [t.added_ns for t in list(self._stats.timings)]  # copied first, as in snapshot

    @property
    def timings_ns(self) -> list[Timing]:
        """(total, update, wait, added) per processed frame, monotonic ns."""
        return list(self._stats.timings)

    @property
    def recording(self) -> LiveRecording | None:
        return self._recorder.shown

    def _need_running(self) -> None:
        if not self._started or self._closed:
            msg = "the engine is not running (start() first)"
            raise LockctlError(msg)
