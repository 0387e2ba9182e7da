"""The engine's runtime: builds the collaborators, owns their lifecycle, reports on them.

:class:`Runtime` is the half of :class:`lockctl.engine.Engine` that does not take the
operator's actions (those are in ``engine.py``, on the subclass): it builds the
collaborators, starts and closes them (neutral first), hears the link's callbacks and
gives the snapshot and the figures.  Every attribute is declared here, once.  The
collaborators and the failsafes are listed in the package's docstring
(``lockctl/engine/__init__.py``); the live data flow is drawn in :mod:`lockctl.engine.live`.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import Any, Self

import numpy as np

from lockctl.core.lock_core import LockCore, StepOutput, event
from lockctl.core.lock_state import LockState
from lockctl.engine.alerts import Alert, Alerts
from lockctl.engine.config import EngineConfig, EngineSnapshot, validate_config
from lockctl.engine.live import ControlLoop, VideoPump
from lockctl.engine.plumbing import Attitudes, Mailbox, Stats, Thruster, Timing
from lockctl.engine.recording import LiveRecorder, LiveRecording, NextName, prepare_recordings
from lockctl.engine.simbridge import SimBridge, SimProcess, start_sim
from lockctl.engine.tuning import hold_switch_interval, realtime_wanted
from lockctl.engine.watchdog import Watchdog
from lockctl.errors import LockctlError
from lockctl.geometry import Box
from lockctl.link.preflight import Preflight, pairs_of
from lockctl.link.vehicle import VehicleLink
from lockctl.video.frames import VideoFrame
from lockctl.video.protocol import VideoSource
from lockctl.video.sources import open_source
from recorder.records import ImuRecord

_SEC = 1_000_000_000
CANCEL_AFTER_S = 0.2  # a stop waits this long for a tracker update, then cancels a plugin's
GIVE_UP_S = 1.0  # and this much longer before it goes on without the core lock
DEFAULT_VIDEO = "rtp://0.0.0.0:5600"  # BlueOS's camera stream


class Runtime:
    """The collaborators of one live session, their lifecycle and their figures."""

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
        # set by close() (and interrupt()): a plugin's worker is killed and its wait ends
        self._cancel = threading.Event()
        self._core = LockCore(
            tracker=config.tracker,
            gains=config.gains,
            tracker_params=config.tracker_params,
            work_size=config.work_size,
            seed=config.seed,
            truth=self._oracle,
            deadline_s=config.tracker_deadline_s,
            cancel=self._cancel,
            policy=config.policy,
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
        self._stop_reason = "shutdown"  # lock_stop's reason at close ("vehicle_lost": gone)
        self._release_switch: Callable[[], None] | None = None
        self._names = NextName(monotonic)
        self.sim: SimProcess | None = None
        self.link: VehicleLink | None = None
        self.source: VideoSource | None = None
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
            prepare_recordings()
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
            ("watchdog", lambda: self._watchdog.run(self._stop)),
        ):
            t = threading.Thread(target=run, name=f"rovlock-{name}", daemon=True)
            t.start()
            self._threads.append(t)

    def _open_parts(self, link_timeout_s: float) -> VideoSource:
        cfg = self.config
        if cfg.vehicle == "sim":
            key = str(cfg.signing_key) if cfg.signing_key else None
            self.sim, link_url, video_url = start_sim(
                object=cfg.object, seed=cfg.seed, disturbance=cfg.disturbance, signing_key=key
            )
            self._bridge = SimBridge(self.sim)
            self._recorder.set_truth(self._bridge.truth_record)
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
            with self.core_held("shutdown"):
                out = self._core.unlock(
                    self._clock(), reason=self._stop_reason, frame_seq=self._last_seq()
                )
                self._recorder.emit(out)
                self._core.state = LockState.STOPPED
            self._cancel.set()  # nothing starts a plugin's worker from now on
            self._recorder.finish()
            self._stop.set()
            self._mailbox.wake()
            for t in self._threads:
                t.join(timeout=2.0)
            self._close_parts()
        finally:
            if self._release_switch is not None:
                self._release_switch()  # idempotent; also when a part's close raised

    @contextmanager
    def core_held(self, why: str) -> Iterator[bool]:
        """The core lock for an operator's stop (stop, e-stop, close), never waited on for
        long: a tracker update holds it at most its deadline, and a plugin's update still
        under way after ``CANCEL_AFTER_S`` is cancelled (its worker killed: the frame fails
        as ``timeout``).  A built-in update still running after ``GIVE_UP_S`` is not
        waited for: the stop goes on without the lock (neutral was sent first, and
        ``Thruster.halted`` keeps the update's command from being sent).  Yields whether
        the lock was got."""
        got = self._core_lock.acquire(timeout=CANCEL_AFTER_S)
        if not got:
            run = self._core.run
            if run is not None:
                run.cancel(f"the operator's {why}")
            if why == "shutdown":
                self._cancel.set()  # a plugin still starting (spawn, init) ends too
            got = self._core_lock.acquire(timeout=GIVE_UP_S)
        try:
            yield got
        finally:
            if got:
                self._core_lock.release()

    def interrupt(self) -> None:
        """A signal arrived (``rovlock lock``'s handler): a plugin being started or
        updated is stopped at once, so that the session can close within a poll slice."""
        self._cancel.set()

    def _close_parts(self) -> None:
        """Idempotent: the link (neutral again, three times), the video, the simulator."""
        if self.link is not None:
            self.link.close()
        if self.source is not None:
            self.source.close()
        self._recorder.close()
        if self.sim is not None:
            self.sim.stop()

    def __enter__(self) -> Self:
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

    def _last_seq(self) -> int:
        """The newest decoded frame's seq (-1 before any): a stop or e-stop is recorded at
        it, so replay ends the segment at that frame; the wall-clock stamp of the event and
        the camera's frame stamps need not share a clock."""
        latest = self._mailbox.latest
        return latest.seq if latest is not None else -1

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
        # the coast policy's pause: locked, yet neutral; said as an alert so the operator
        # does not read "locked" as "holding" (lockctl.core.lost_policy)
        coasting = core.state == LockState.LOCKED and core.coasting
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
            alerts=self._alerts.texts() + ((Alert.TRACK_COASTING.value,) if coasting else ()),
            object=cfg.object,
            disturbance=cfg.disturbance,
            gains=cfg.gains,
            video_counters=self.video_counters(),
            preflight=pairs_of(self.preflight),
            coasting=coasting,
        )

    @property
    def sim_truth(self) -> SimBridge | None:
        """What only the simulator knows (its truth now and of a frame), None with a real
        vehicle: ``rovlock lock`` measures the true displacement through it."""
        return self._bridge

    def video_counters(self) -> dict[str, int]:
        """The receive counters since the source opened (RTP: lockctl.video.rtp_source.counters)."""
        return dict(self.source.counters()) if self.source is not None else {}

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
    def state(self) -> LockState:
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
