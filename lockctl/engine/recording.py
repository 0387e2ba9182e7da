"""The engine's recording: one MCAP file per lock, from its start to its stop.

:class:`LiveRecorder` holds the recording being written (at most one), the last one
(for the snapshot's figures after a stop) and the frames since the last keyframe, so a
recording that starts mid-stream still decodes from its first frame.  It owns the
DISK ERROR alert: raised when the writer fails, cleared when a later recording opens.

A recording starts with a lock (``Engine.start_lock``) and ends with its stop, an e-stop,
a disk error or the engine's close.  Its metadata follows ``schema/session.schema.json``
(built by :mod:`lockctl.metadata`).
"""

from __future__ import annotations

import platform
import threading
from collections.abc import Callable
from pathlib import Path
from typing import Any

from lockctl.core.lock_core import LockCore, StepOutput, event
from lockctl.engine.alerts import Alert, Alerts
from lockctl.engine.config import EngineConfig
from lockctl.engine.truth import TruthTarget, TruthWorker
from lockctl.errors import LockctlError
from lockctl.metadata import (
    SafetyTimings,
    SessionInfo,
    VehicleInfo,
    VideoInfo,
    config_text,
    session_metadata,
)
from lockctl.video.frames import VideoFrame
from recorder.errors import RecorderError
from recorder.naming import next_free_path
from recorder.records import FrameRecord, Record
from recorder.typestore import get_typestore, session_validator
from recorder.writer import SessionWriter, WriterStats

_SEC = 1_000_000_000
GOP_LIMIT = 600  # frames kept since the last keyframe (20 s at 30 fps)
CONFIG_TITLE = "rovlock lock session configuration"
CONFIG_FIELDS = (
    "vehicle",
    "video",
    "out_dir",
    "tracker",
    "object",
    "disturbance",
    "seed",
    "work_size",
    "signing_key",
)


class LiveRecording:
    """A started SessionWriter and its path; ``finish`` returns an error text or ""."""

    def __init__(self, writer: SessionWriter) -> None:
        self.writer = writer
        self.path: Path = writer.path
        self.final: Path | None = None
        #: where the truth worker submits this recording's /sim/truth
        self.truth = TruthTarget(self.submit)

    def submit(self, record: Record) -> bool:
        return self.writer.submit(record)

    @property
    def stats(self) -> WriterStats:
        """What the writer has written (records, frames, bytes, drops, duration)."""
        return self.writer.stats

    @property
    def on_disk(self) -> Path | None:
        """What is really on disk: the finished file, the ``.part`` a writer error left,
        or None."""
        return self.writer.on_disk

    @property
    def error(self) -> BaseException | None:
        """The writer's error, if it stopped on one."""
        return self.writer.error

    def finish(self, timeout_s: float = 30.0) -> str:
        try:
            self.final = self.writer.finish(timeout=timeout_s)
        except RecorderError as exc:
            return str(exc)
        return ""


def prepare_recordings() -> None:
    """Build once what every recording's writer needs (rosbags' typestore with rovlock's
    message types, ~0.7 s of imports and .msg parsing; the metadata's validator, ~0.3 s),
    at engine start: the first lock would otherwise do it while it holds the core lock,
    and the control loop would step no frame for that long."""
    get_typestore()
    session_validator()


def start_recording(
    out_dir: Path,
    name: tuple[str, str, str],
    *,
    allow_truth: bool,
    metadata: Callable[[Path], dict[str, Any]],
    config_text: str,
) -> LiveRecording:
    """Name the file by the scheme (next free repeat of ``name`` = disturbance, object,
    tracker) and open its writer; ``metadata`` is built for the chosen path."""
    try:
        path = next_free_path(out_dir, *name, allow_truth=allow_truth)
        # next_free: a session started at the same moment into the same folder may take
        # this name first; the writer then creates the next free -rN atomically
        writer = SessionWriter(
            path, metadata=metadata(path), config_text=config_text, next_free=True
        )
        writer.open()
    except RecorderError as exc:
        raise LockctlError(str(exc)) from None
    return LiveRecording(writer)


def open_live_recording(
    cfg: EngineConfig,
    core: LockCore,
    frame: VideoFrame,
    *,
    timings: SafetyTimings,
    video_source: str,
    mode: str,
    params: dict[str, float],
    preflight: dict[str, Any] | None,
    sim_config: Any,
    clock: Callable[[], int],
    receive: Callable[[], dict[str, Any]] | None = None,
) -> LiveRecording:
    """The recording of a lock on ``frame``, its metadata built by lockctl.metadata."""
    sim = cfg.vehicle == "sim"
    vehicle = VehicleInfo(
        url=cfg.vehicle,
        mode=mode,
        signing=cfg.signing_key is not None,
        autopilot="ArduSub (rovlock simulator)" if sim else "ArduSub",
        params=params,
        preflight=preflight,
    )
    video = VideoInfo(
        video_source,
        frame.fmt,
        frame.width,
        frame.height,
        receive=receive() if receive is not None else None,
    )

    def metadata(path: Path) -> dict[str, Any]:
        return session_metadata(
            SessionInfo(
                path=path,
                object=cfg.object,
                disturbance=cfg.disturbance,
                core=core,
                severity=getattr(sim_config, "severity", None),
                gains=cfg.gains,
                timings=timings,
                vehicle=vehicle,
                video=video,
                started_ns=clock(),
                host=platform.node(),
                working_size=cfg.work_size,
                simulator=sim_config,
            )
        )

    text = config_text(CONFIG_TITLE, {k: getattr(cfg, k) for k in CONFIG_FIELDS}, cfg.gains)
    return start_recording(
        cfg.out_dir,
        (cfg.disturbance, cfg.object, cfg.tracker),
        allow_truth=sim,
        metadata=metadata,
        config_text=text,
    )


def frame_record(vf: VideoFrame) -> FrameRecord:
    return FrameRecord(vf.seq, vf.stamp_ns, vf.fmt, vf.data, vf.width, vf.height)


class LiveRecorder:
    """The recording being written, if any; every submit is a no-op without one."""

    def __init__(self, alerts: Alerts) -> None:
        self._alerts = alerts
        self._lock = threading.Lock()
        self._gop: list[VideoFrame] = []
        self._pinned = False  # a lock is starting: keep the GOP of its frame (see pin)
        self.current: LiveRecording | None = None
        self.last: LiveRecording | None = None
        #: asks the simulator for each recorded frame's truth (None with a real vehicle)
        self._truth: TruthWorker | None = None
        #: the source's receive counters (RTP), for the recording's video_counters event
        self.counters: Callable[[], dict[str, int]] | None = None
        self._counters_at_begin: dict[str, int] = {}
        self._last: VideoFrame | None = None

    def set_truth(self, truth: Callable[[VideoFrame], Record]) -> None:
        """Record ``truth(frame)`` (``/sim/truth``) for every recorded frame, asked for by a
        worker thread (lockctl.engine.truth): a slow simulator delays no frame or lock."""
        self._truth = TruthWorker(truth)

    def close(self) -> None:
        """End the truth worker (after the last ``finish``)."""
        if self._truth is not None:
            self._truth.close()

    @property
    def shown(self) -> LiveRecording | None:
        """The recording being written, else the last one (the snapshot's figures)."""
        return self.current or self.last

    def frame(self, vf: VideoFrame) -> None:
        """Every received frame: kept from the last keyframe on, recorded while recording."""
        with self._lock:
            if vf.keyframe and not self._pinned:
                self._gop = [vf]
            elif self._gop and len(self._gop) < GOP_LIMIT * (2 if self._pinned else 1):
                self._gop.append(vf)
            if self.current is not None:
                self._frame(self.current, vf)

    def _frame(self, rec: LiveRecording, vf: VideoFrame) -> None:
        """The frame as recorded, its truth, and its damage: a ``video_damage`` event for
        every frame the link damaged (lost data, or decoded from a damaged reference)."""
        rec.submit(frame_record(vf))
        if self._truth is not None:
            self._truth.put(rec.truth, vf)
        if vf.damage:
            rec.submit(
                event(
                    vf.stamp_ns,
                    "video_damage",
                    vf.seq,
                    damage=vf.damage,
                    lost_packets=vf.lost_packets,
                )
            )
        self._last = vf

    def pin(self, pinned: bool = True) -> None:
        """Hold the frames from the current keyframe on until ``begin`` (or ``pin(False)``):
        a lock takes time (the tracker's init, the file's creation) and a keyframe arriving
        meanwhile must not drop the lock frame and its GOP from the recording."""
        with self._lock:
            self._pinned = pinned

    def begin(self, rec: LiveRecording, *first: Record) -> None:
        """Write to ``rec`` from now on: ``first`` records, then the frames since the last
        keyframe (so the file decodes), then every new frame."""
        self._alerts.clear(Alert.DISK_ERROR)  # a recording that opens: the disk works again
        with self._lock:
            self.current = rec
            self._counters_at_begin = self.counters() if self.counters is not None else {}
            for r in first:
                rec.submit(r)
            for vf in self._gop:
                self._frame(rec, vf)
            self._pinned = False

    def submit(self, record: Record) -> None:
        rec = self.current
        if rec is not None:
            rec.submit(record)

    def emit(self, out: StepOutput) -> None:
        """The records of a LockCore step (or unlock, fail, e-stop)."""
        rec = self.current
        if rec is not None:
            for record in out.records:
                rec.submit(record)

    def error(self) -> BaseException | None:
        """The writer's error, if the recording being written has one."""
        rec = self.current
        return rec.writer.error if rec is not None else None

    def show_error(self, err: BaseException | None) -> None:
        """Raise DISK ERROR for a writer error (the watchdog calls it after failing the
        lock on it, so a snapshot that shows the alert already shows the state)."""
        if err is not None:
            self._alerts.raise_(Alert.DISK_ERROR, str(err))

    def finish(self) -> None:
        """Finish the recording being written (no-op without one); an error is shown."""
        with self._lock:
            rec, self.current = self.current, None
        if rec is None:
            return
        self.last = rec
        if self._truth is not None:
            self._truth.drain(rec.truth)
            final = self._last
            if rec.truth.missing and final is not None:  # the simulator did not keep up
                missing = rec.truth.missing
                rec.submit(event(final.stamp_ns, "truth_missing", final.seq, frames=missing))
        now = self.counters() if self.counters is not None else {}
        then, last = self._counters_at_begin, self._last
        if now and last is not None:  # what the link did during this recording
            delta = {k: v - then.get(k, 0) for k, v in now.items()}
            rec.submit(event(last.stamp_ns, "video_counters", last.seq, **delta))
        err = rec.finish()
        if err:
            self._alerts.raise_(Alert.DISK_ERROR, err)


class NextName:
    """The file the next lock would record to, for the snapshot: the folder is listed at
    most once a second (snapshots come at UI rates and a dataset folder can be large)."""

    def __init__(self, mono: Callable[[], int]) -> None:
        self._mono = mono
        self._cached: tuple[tuple[str, ...], int, str | None] | None = None

    def get(
        self, out_dir: Path, disturbance: str, object: str, tracker: str, *, after: str = ""
    ) -> str | None:
        """``after``: the last file recorded; a new one makes the cached name stale at once
        (it is that very file's name)."""
        now, key = self._mono(), (str(out_dir), disturbance, object, tracker, after)
        cached = self._cached
        if cached is not None and cached[0] == key and now - cached[1] < _SEC:
            return cached[2]
        try:
            name: str | None = next_free_path(*key[:4]).name
        except Exception:  # noqa: BLE001 - a missing folder shows as no name
            name = None
        self._cached = (key, now, name)
        return name
