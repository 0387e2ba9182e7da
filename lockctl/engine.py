"""The live engine: video in, vehicle link, the control loop and the recorder, in threads.

Threads and queues (all bounded):

- ``video``: reads the source, keeps the frames since the last keyframe (so a recording
  can start decodable), hands every frame to the writer while recording, and leaves the
  newest decoded frame in a one-slot mailbox (newest-frame policy: a slow tracker skips
  frames, every frame is still recorded, the ``/lock/track`` records say which were
  processed);
- ``control``: waits for the mailbox, steps :class:`~lockctl.session.LockCore`, sends
  MANUAL_CONTROL at once, and runs the failsafe watchdog every 20 ms;
- the link's own reader and sender threads (``lockctl.link``), which repeat the command
  at 25 Hz and fall back to neutral by themselves if the control loop stops refreshing it;
- the writer's thread (``recorder.writer``).

Failsafes: track lost -> neutral on that frame; link lost (no heartbeat for 2 s) or video
stalled (0.5 s) -> neutral and state ``lost``; writer error -> neutral and a DISK ERROR
alert; e-stop -> neutral and disarm.  Every state but ``locked`` sends only neutral, and
``close`` sends neutral before it finishes the recording.  The threads' code is in
``lockctl.engine_loops``, the recording's in ``lockctl.engine_rec``, the simulator's in
``lockctl.engine_sim`` (SimVehicle in its own process, reached over UDP; ground truth).
"""

from __future__ import annotations

import sys
import threading
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from lockctl.control import DEFAULT_GAINS, Gains, ManualControl
from lockctl.deviation import Deviation
from lockctl.engine_loops import (  # noqa: F401 - the alert texts are part of the API
    ALERT_GCS,
    ALERT_LINK,
    ALERT_TRACK,
    ALERT_VIDEO,
    STALL_NS,
    EngineLoops,
)
from lockctl.engine_rec import Recording, open_recording
from lockctl.errors import LockctlError
from lockctl.geometry import Box
from lockctl.link import VehicleLink, parse_url
from lockctl.session import LockCore, StepOutput, event
from lockctl.trackers import ALL_TRACKERS
from lockctl.video import VideoFrame, open_source
from recorder.naming import AcquisitionName
from recorder.records import ImuRecord

_SEC = 1_000_000_000
SWITCH_INTERVAL_S = 0.0005


@dataclass(frozen=True)
class EngineConfig:
    vehicle: str = "sim"  # "sim" or a pymavlink URL
    video: str | None = None  # None: the simulator's stream / BlueOS default
    out_dir: Path = Path("recordings")
    tracker: str = "csrt"
    object: str = "s"  # s | l | own code
    disturbance: str = "no"  # no | bubble | with
    gains: Gains = DEFAULT_GAINS
    seed: int = 0
    work_size: tuple[int, int] | None = None  # tracker working size, None = camera size
    signing_key: Path | None = None


@dataclass(frozen=True)
class EngineSnapshot:
    state: str  # idle | locked | lost | stopped
    vehicle: str  # "built-in simulator" or the URL
    link_ok: bool
    armed: bool
    mode: str
    yaw: float
    depth: float
    heartbeat_age_s: float
    tracker: str
    processed_fps: float
    latency_ms: float
    frame_seq: int
    frame_size: tuple[int, int]
    ref_box: Box | None
    box: Box | None
    deviation: Deviation | None
    command: ManualControl
    recording: str | None  # acquisition file name being (or to be) written
    rec_duration_s: float
    rec_bytes: int
    rec_frames: int
    rec_drops: int
    alerts: tuple[str, ...]  # "TRACK LOST", "LINK LOST", "VIDEO STALLED", "DISK ERROR: ..."
    object: str
    disturbance: str
    gains: Gains
    # the RTP receive counters (lockctl.video_rtp.counters); empty for other sources
    video_counters: dict[str, int] = field(default_factory=dict)


@dataclass
class _Stats:
    processed: deque[int] = field(default_factory=lambda: deque(maxlen=120))
    # per processed frame: (arrival -> MANUAL_CONTROL sent, the tracker's update, the wait
    # for the previous update to end, the engine's own added time = total - update - wait)
    timings: deque[tuple[int, int, int, int]] = field(default_factory=lambda: deque(maxlen=5000))
    busy_until: int = 0
    frames: int = 0
    steps: int = 0


def validate_config(config: EngineConfig) -> None:
    """One-line LockctlError for bad input, before anything is started."""
    if config.tracker not in ALL_TRACKERS:
        msg = f"unknown tracker {config.tracker!r}: one of {', '.join(ALL_TRACKERS)}"
        raise LockctlError(msg)
    if config.tracker == "truth" and config.vehicle != "sim":
        msg = "tracker 'truth' is the simulator's oracle: it needs --vehicle sim"
        raise LockctlError(msg)
    try:
        AcquisitionName(config.disturbance, config.object, config.tracker)
    except Exception as exc:  # RecorderError: say it as ours
        raise LockctlError(str(exc)) from None
    if config.vehicle != "sim":
        parse_url(config.vehicle)
    if config.video is not None:
        open_source(config.video)  # parses only; nothing is opened
    if config.work_size is not None and (
        len(config.work_size) != 2 or min(int(v) for v in config.work_size) < 16
    ):
        msg = f"working size {config.work_size!r} must be (width, height), each >= 16"
        raise LockctlError(msg)


class Engine(EngineLoops):
    """The live session engine (the API the terminal UI drives; see docs/engine.md)."""

    def __init__(self, config: EngineConfig, *, clock: Callable[[], int] = time.time_ns,
                 monotonic: Callable[[], int] = time.monotonic_ns) -> None:  # fmt: skip
        validate_config(config)
        self.config = config
        self._clock, self._mono = clock, monotonic
        self._core = LockCore(tracker=config.tracker, gains=config.gains,
                              work_size=config.work_size, seed=config.seed,
                              truth=self._oracle)  # fmt: skip
        self._stepping: VideoFrame | None = None  # the frame being stepped (for the oracle)
        self._core_lock = threading.RLock()
        self._rec_lock = threading.Lock()
        self._mail = threading.Condition()
        self._newest: VideoFrame | None = None
        self._latest: VideoFrame | None = None
        self._gop: list[VideoFrame] = []
        self._atts: deque[ImuRecord] = deque(maxlen=200)
        self._rec: Recording | None = None
        self._last_rec: Recording | None = None
        self._stop = threading.Event()
        self._halt = False  # set by e-stop and close: only neutral until the next lock
        self._threads: list[threading.Thread] = []
        self._alerts: dict[str, str] = {}
        self._stats = _Stats()
        self._last_frame_mono = 0
        self._last_out: StepOutput | None = None
        self._started = self._closed = False
        self._switch: float | None = None
        self._next_name: tuple[tuple[str, ...], int, str | None] | None = None
        self._video_at_lock: dict[str, int] = {}
        self.sim: Any = None
        self.link: VehicleLink | None = None
        self.source: Any = None
        self.params: dict[str, float] = {}
        self.on_step: Callable[[VideoFrame, StepOutput], None] | None = None

    # -- lifecycle ------------------------------------------------------------------------
    def start(self, *, link_timeout_s: float = 5.0) -> None:
        """Threads up; neutral MANUAL_CONTROL flows at once.  LockctlError when unreachable."""
        if self._started:
            return
        self._started = True
        # Several Python threads share the GIL; at the default 5 ms switch interval a frame
        # can wait that long for the control thread to run (measured: wake-up p99 49 ms
        # against 6 ms at 0.5 ms, bench/bench_engine.py).  Restored by close().
        self._switch = sys.getswitchinterval()
        sys.setswitchinterval(min(self._switch, SWITCH_INTERVAL_S))
        try:
            self._open_parts(link_timeout_s)
        except BaseException:
            self._closed = False
            self.close()
            raise
        if self._closed:  # close() came from another thread while the parts were opening
            self._close_parts()
            return
        for name, fn in (("video", self._video_loop), ("control", self._control_loop)):
            t = threading.Thread(target=fn, name=f"rovlock-{name}", daemon=True)
            t.start()
            self._threads.append(t)

    def _open_parts(self, link_timeout_s: float) -> None:
        cfg = self.config
        if cfg.vehicle == "sim":
            from lockctl.engine_sim import start_sim

            self.sim, link_url, video_url = start_sim(cfg)
            self.source = open_source(cfg.video or video_url)
        else:
            link_url = cfg.vehicle
            self.source = open_source(cfg.video or "rtp://0.0.0.0:5600")
        self.source.open()
        if self.sim is not None:
            self.sim.start()
        self.link = VehicleLink(
            link_url, signing_key=cfg.signing_key, on_record=self._on_mav,
            on_attitude=self._on_attitude, on_event=self._on_link_event,
        )  # fmt: skip
        self.link.open(timeout_s=link_timeout_s)
        self.params = self.link.read_params(timeout_s=1.5)

    def close(self) -> None:
        """Neutral first, then the recording finished, then everything stopped.  Idempotent."""
        if self._closed:
            return
        self._closed = True
        self._halt = True
        if self.link is not None:
            self.link.neutral()
        with self._core_lock:
            self._emit(
                self._core.unlock(self._clock(), reason="shutdown", frame_seq=self._last_seq())
            )
            self._core.state = "stopped"
        self._finish_recording()
        self._stop.set()
        with self._mail:
            self._mail.notify_all()
        for t in self._threads:
            t.join(timeout=2.0)
        self._close_parts()
        if self._switch is not None:
            sys.setswitchinterval(self._switch)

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

    # -- operator actions -------------------------------------------------------------------
    def start_lock(self, box: Box) -> None:
        """Validate the box on the newest frame, start recording, lock.  No thrust on error."""
        self._need_running()
        with self._core_lock:
            frame = self._latest
            if frame is None or frame.frame_bgr is None:
                msg = "no camera frame yet: cannot lock"
                raise LockctlError(msg)
            if self.link is None or not self.link.link_ok():
                msg = "the vehicle link is down (no heartbeat): cannot lock"
                raise LockctlError(msg)
            if self._mono() - self._last_frame_mono > STALL_NS:
                msg = "the video has stalled: cannot lock"
                raise LockctlError(msg)
            if self._core.state == "locked":
                self._send_neutral()
                self._emit(self._core.unlock(self._clock(), reason="relock", frame_seq=frame.seq))
            self._finish_recording()
            self._halt = False  # a new lock is the operator's word to thrust again
            out = self._core.lock(frame, box, self._attitude_for(frame), self._clock())
            if self._halt:  # e-stop pressed during the tracker's init (Boosting: ~1 s)
                self._core.estop(self._clock())
                self._send_neutral()
                msg = "e-stop pressed while locking: not locked"
                raise LockctlError(msg)
            try:
                rec = open_recording(self, frame)
            except LockctlError:
                self._core.unlock(self._clock(), reason="recording failed")
                self._send_neutral()
                raise
            with self._rec_lock:
                self._rec = rec
                if self.sim is not None:
                    from lockctl.engine_sim import camera_info

                    rec.submit(camera_info(self.sim.config, frame))
                for vf in self._gop:  # from the last keyframe on, so the file decodes
                    self._submit_frame(rec, vf)
                self._video_at_lock = self.video_counters()
            self._emit(out)
            self._alerts.pop(ALERT_TRACK, None)
            self._alerts.pop("ENGINE", None)
            # frames that arrived during init (Boosting trains ~1 s) waited for the lock, not
            # for the engine: counted as wait, like the wait for a slow update
            self._stats.busy_until = self._mono()

    def stop_lock(self) -> None:
        """Neutral, state idle, recording finished."""
        with self._core_lock:
            self._send_neutral()
            self._emit(self._core.unlock(self._clock(), frame_seq=self._last_seq()))
        self._finish_recording()

    def _last_seq(self) -> int:
        """The newest decoded frame's seq (-1 before any): a stop or e-stop is recorded at
        it, so replay ends the segment at that frame; the wall-clock stamp of the event and
        the camera's frame stamps need not share a clock."""
        latest = self._latest
        return latest.seq if latest is not None else -1

    def estop(self) -> None:
        """Neutral + disarm; always works, also while a slow tracker update runs."""
        self._halt = True  # the control thread sends nothing but neutral from now on
        self._send_neutral()
        got = self._core_lock.acquire(timeout=1.0)
        try:
            self._emit(self._core.estop(self._clock(), frame_seq=self._last_seq()))
        finally:
            if got:
                self._core_lock.release()
        self._send_neutral()
        if self.link is not None:
            try:
                self.link.disarm(timeout_s=2.0)
            except LockctlError as exc:
                self._alerts["DISARM"] = f"DISARM FAILED: {exc}"
        self._finish_recording()
        # _halt stays set: nothing but neutral until the operator locks again

    def arm(self) -> None:
        self._vehicle_action("arm", lambda lk: lk.arm())

    def disarm(self) -> None:
        self._vehicle_action("disarm", lambda lk: lk.disarm())

    def set_mode(self, name: str) -> None:
        self._vehicle_action("mode", lambda lk: lk.set_mode(name), mode=name)

    def _vehicle_action(self, kind: str, fn: Callable[[VehicleLink], None], **detail: Any) -> None:
        self._need_running()
        assert self.link is not None
        fn(self.link)
        self._record(event(self._clock(), kind, -1, **detail))

    def set_gains(self, gains: Gains) -> None:
        with self._core_lock:
            self.config = replace(self.config, gains=gains)
            self._record(self._core.set_gains(gains, self._clock()))

    def set_tracker(self, name: str) -> None:
        if name not in ALL_TRACKERS or (name == "truth" and self.config.vehicle != "sim"):
            msg = f"unknown tracker {name!r}: one of {', '.join(self._trackers())}"
            raise LockctlError(msg)
        with self._core_lock:
            self._core.set_tracker(name)
            self.config = replace(self.config, tracker=name)

    def set_experiment(self, *, object: str, disturbance: str) -> None:
        with self._core_lock:
            if self._core.state == "locked":
                msg = "change the experiment only while not locked"
                raise LockctlError(msg)
            try:
                AcquisitionName(disturbance, object, self.config.tracker)
            except Exception as exc:
                raise LockctlError(str(exc)) from None
            if self.sim is not None and object != self.config.object:
                msg = (f"the simulator's scene is fixed at start (object {self.config.object}):"
                       " restart it to change the object")  # fmt: skip
                raise LockctlError(msg)
            if self.sim is not None and disturbance != self.config.disturbance:
                self.sim.set_disturbance(disturbance)
            self.config = replace(self.config, object=object, disturbance=disturbance)

    def mark(self, text: str) -> None:
        self._record(event(self._clock(), "mark", self._last_seq(), text=text))

    def truth_box(self) -> Box | None:
        """The simulator's true target box now (None with a real vehicle or out of view)."""
        if self.sim is None:
            return None
        box = self.sim.truth().box
        return Box(*box) if box is not None else None

    def _oracle(self) -> Box | None:
        """The truth tracker's answer: the true box of the very picture being stepped."""
        if self.sim is None:
            return None
        from lockctl.engine_sim import frame_truth

        t = frame_truth(self.sim, self._stepping)
        return Box(*t.box) if t.box is not None and t.visible else None

    # -- observation ----------------------------------------------------------------------
    def latest_frame(self) -> tuple[int, np.ndarray] | None:
        f = self._latest
        return (f.seq, f.frame_bgr) if f is not None and f.frame_bgr is not None else None

    def snapshot(self) -> EngineSnapshot:
        core, st = self._core, self.link.status() if self.link is not None else None
        rec = self._rec or self._last_rec
        ws = rec.writer.stats if rec is not None else None
        now = self._mono()
        times = [t for t in self._stats.processed if now - t < _SEC]
        lat = self._stats.timings
        f = self._latest
        return EngineSnapshot(
            state=core.state,
            vehicle="built-in simulator" if self.config.vehicle == "sim" else self.config.vehicle,
            link_ok=bool(st and st.link_ok), armed=bool(st and st.armed),
            mode=st.mode if st else "?", yaw=st.yaw if st else float("nan"),
            depth=st.depth if st else float("nan"),
            heartbeat_age_s=st.heartbeat_age_s if st else float("inf"),
            tracker=self.config.tracker, processed_fps=float(len(times)),
            latency_ms=lat[-1][0] / 1e6 if lat else 0.0,
            frame_seq=f.seq if f else -1, frame_size=(f.width, f.height) if f else (0, 0),
            ref_box=core.ref_box, box=core.box, deviation=core.deviation, command=core.command,
            recording=rec.path.name if rec is not None else self.next_name(),
            rec_duration_s=ws.duration_s if ws else 0.0, rec_bytes=ws.bytes if ws else 0,
            rec_frames=ws.frames if ws else 0, rec_drops=ws.drops if ws else 0,
            alerts=tuple(self._alerts.values()), object=self.config.object,
            disturbance=self.config.disturbance, gains=self.config.gains,
            video_counters=self.video_counters(),
        )  # fmt: skip

    def video_counters(self) -> dict[str, int]:
        """The receive counters since the source opened (RTP: lockctl.video_rtp.counters)."""
        fn = getattr(self.source, "counters", None)
        return dict(fn()) if fn is not None else {}

    def next_name(self) -> str | None:
        """The file the next lock would record to (the folder is listed at most once a
        second: snapshots come at UI rates and a dataset folder can be large)."""
        from recorder.naming import next_free_path

        cfg, now = self.config, self._mono()
        key = (str(cfg.out_dir), cfg.disturbance, cfg.object, cfg.tracker)
        cached = self._next_name
        if cached is not None and cached[0] == key and now - cached[1] < _SEC:
            return cached[2]
        try:
            name: str | None = next_free_path(*key).name
        except Exception:  # noqa: BLE001 - a missing folder shows as no name
            name = None
        self._next_name = (key, now, name)
        return name

    @property
    def state(self) -> str:
        return self._core.state

    @property
    def core(self) -> LockCore:
        return self._core

    @property
    def latencies_ns(self) -> list[int]:
        """Added latency per processed frame: frame available -> MANUAL_CONTROL sent, minus
        the tracker's own update and minus any wait for the previous update to finish."""
        return [t[3] for t in self._stats.timings]

    @property
    def timings_ns(self) -> list[tuple[int, int, int, int]]:
        """(total, update, wait, added) per processed frame, monotonic ns."""
        return list(self._stats.timings)

    @property
    def recording(self) -> Recording | None:
        return self._rec or self._last_rec

    def _need_running(self) -> None:
        if not self._started or self._closed:
            msg = "the engine is not running (start() first)"
            raise LockctlError(msg)

    def _trackers(self) -> tuple[str, ...]:
        return ALL_TRACKERS if self.config.vehicle == "sim" else ALL_TRACKERS[:-1]
