"""Export a recording to a Rerun recording (``.rrd``): ``rovlock export --to rerun``.

Rerun's own MCAP import (``rerun mcap convert``) shows a JPEG recording's camera and the
IMU, but keeps ``/camera/video`` (H.264) and ``/lock/annotations`` as opaque messages: an
H.264 recording shows no picture and no recording shows the boxes.  This export logs
what a reader of the paper wants to see, on the recording's own time:

=================================  ==============================================
entity                             from
=================================  ==============================================
``camera/image``                   the frames: ``EncodedImage`` (JPEG) or
                                   ``VideoStream`` (H.264 samples, keyframes marked)
``camera/image/reference``         the deviation's reference box, red (the paper's)
``camera/image/tracked``           the tracker's box, blue; ``track_lost`` boxes grey
``camera/image/truth``             simulator only: the true target box, green
``lock/dx|dy|ds|dyaw``             the deviations, as scalars
``command/x|y|z|r``                the MANUAL_CONTROL values sent
``vehicle/roll|pitch|yaw``         the attitude (IMU)
``truth/x|y|z|yaw``                simulator only: the true pose
``events``                         lock start/stop, track lost, ... as text logs
=================================  ==============================================

Timelines: ``stamp`` (the frame's stamp, so a box and its frame share one instant; IMU
and events at their own stamps) and ``frame`` (the frame sequence number, on every
per-frame entity).  The raw MAVLink frames are left out (``rovlock export --to rosbag2``
keeps them).  rerun-sdk is an optional dependency: ``pip install 'rovlock[rerun]'``.
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from recorder import records as R
from recorder.errors import RovlockError
from recorder.files import part_path_for
from recorder.formats import frame_format
from replay.errors import ReplayError
from replay.export.output import ExportResult, check_exportable, publish, refuse_existing

RED = (230, 30, 30)
BLUE = (30, 90, 240)
GREY = (150, 150, 150)
GREEN = (40, 200, 60)
APPLICATION_ID = "rovlock"
#: scalar rows buffered per entity before they are sent as one column batch
COLUMN_ROWS = 4096
#: how long the final flush to the file may take (it is quick unless the disk failed)
FLUSH_TIMEOUT_S = 30.0


def _rerun() -> Any:
    # rerun's Rust logger would print its own lines on stderr next to rovlock's one line
    os.environ.setdefault("RUST_LOG", "off")
    try:
        import rerun as rr
    except ImportError:
        msg = "export --to rerun needs rerun-sdk: pip install 'rovlock[rerun]'"
        raise ReplayError(msg) from None
    return rr


class _Logger:
    """Turns recorded records into Rerun log calls on one RecordingStream."""

    def __init__(self, rr: Any, stream: Any) -> None:
        self.rr = rr
        self.stream = stream
        self.count = 0
        self.entities: set[str] = set()
        self.video_started = False
        self._stamp = 0
        self._frame: int | None = None
        # entity -> (stamps, frame numbers or None, values) not sent yet
        self._columns: dict[str, tuple[list[int], list[int | None], list[float]]] = {}

    def _at(self, stamp_ns: int, frame_seq: int | None) -> None:
        self._stamp = stamp_ns
        self._frame = frame_seq if frame_seq is not None and frame_seq >= 0 else None
        self.stream.reset_time()
        self.stream.set_time("stamp", timestamp=np.datetime64(stamp_ns, "ns"))
        if frame_seq is not None and frame_seq >= 0:
            self.stream.set_time("frame", sequence=frame_seq)

    def log(self, entity: str, archetype: Any) -> None:
        self.stream.log(entity, archetype)
        self.entities.add(entity)
        self.count += 1

    def scalars(self, prefix: str, values: dict[str, float]) -> None:
        """Buffered and sent as columns: one log call a value would cost ~5x more."""
        for name, value in values.items():
            entity = f"{prefix}/{name}"
            col = self._columns.setdefault(entity, ([], [], []))
            col[0].append(self._stamp)
            col[1].append(self._frame)
            col[2].append(float(value))
            self.count += 1
            if len(col[0]) >= COLUMN_ROWS:
                self._send(entity)

    def _send(self, entity: str) -> None:
        rr = self.rr
        stamps, frames, values = self._columns.pop(entity)
        indexes = [rr.TimeColumn("stamp", timestamp=np.asarray(stamps, dtype="datetime64[ns]"))]
        if frames[0] is not None:  # an entity's rows all have a frame, or none has
            indexes.append(rr.TimeColumn("frame", sequence=frames))
        self.stream.send_columns(
            entity, indexes=indexes, columns=rr.Scalars.columns(scalars=values)
        )
        self.entities.add(entity)

    def finish(self) -> None:
        for entity in list(self._columns):
            self._send(entity)

    def box(self, entity: str, box: R.BoxT, color: tuple[int, int, int], label: str) -> None:
        rr = self.rr
        self.log(
            entity,
            rr.Boxes2D(
                array=[box], array_format=rr.Box2DFormat.XYWH, colors=[color], labels=[label]
            ),
        )

    def record(self, r: Any) -> None:
        rr = self.rr
        if isinstance(r, R.FrameRecord):
            self._at(r.stamp_ns, r.seq)
            fmt = frame_format(r.fmt)
            if not fmt.in_order:  # a picture of its own (JPEG)
                self.log(
                    "camera/image", rr.EncodedImage(contents=r.data, media_type=fmt.media_type)
                )
            else:
                if not self.video_started:  # the codec once, for the whole stream
                    self.stream.log(
                        "camera/image", rr.VideoStream(codec=rr.VideoCodec.H264), static=True
                    )
                    self.video_started = True
                self.log(
                    "camera/image",
                    rr.VideoStream(
                        codec=rr.VideoCodec.H264,
                        sample=r.data,
                        is_keyframe=fmt.keyframe(r.data),
                    ),
                )
        elif isinstance(r, R.TrackRecord):
            self._at(r.stamp_ns, r.frame_seq)
            color, label = (BLUE, r.tracker) if r.ok else (GREY, f"{r.tracker}: {r.failure}")
            self.box("camera/image/tracked", r.box, color, label)
        elif isinstance(r, R.DeviationRecord):
            self._at(r.stamp_ns, r.frame_seq)
            self.box("camera/image/reference", r.ref_box, RED, "reference")
            self.scalars("lock", {"dx": r.dx, "dy": r.dy, "ds": r.ds, "dyaw": r.dyaw})
        elif isinstance(r, R.CommandRecord):
            self._at(r.stamp_ns, r.frame_seq)
            self.scalars("command", {"x": r.x, "y": r.y, "z": r.z, "r": r.r})
        elif isinstance(r, R.ImuRecord):
            self._at(r.stamp_ns, None)
            self.scalars("vehicle", {"roll": r.roll, "pitch": r.pitch, "yaw": r.yaw})
        elif isinstance(r, R.TruthRecord):
            self._at(r.stamp_ns, r.frame_seq)
            if r.visible:
                self.box("camera/image/truth", r.box, GREEN, "truth")
            self.scalars("truth", {"x": r.x, "y": r.y, "z": r.z, "yaw": r.yaw})
        elif isinstance(r, R.EventRecord):
            self._at(r.stamp_ns, r.frame_seq)
            level = (
                "WARN" if r.kind in ("track_lost", "link_lost", "estop", "disk_error") else "INFO"
            )
            detail = "" if r.detail in ("", "{}") else f" {r.detail}"
            self.log("events", rr.TextLog(f"{r.kind}{detail}", level=level))


def export_rerun(
    source: str | os.PathLike[str],
    output: str | os.PathLike[str],
    *,
    clock: Callable[[], int] = time.perf_counter_ns,
    salvage: bool = False,
) -> ExportResult:
    """Write ``output`` (``.rrd``) from the recording ``source``; an ``ExportResult``.

    Written as ``NAME.rrd.part`` and renamed when complete; an existing output is never
    replaced and a failed export leaves nothing behind.  A damaged recording is refused
    (``DamagedError``) unless ``salvage``: then its intact records are written and the
    result's ``skipped`` names what was left out, as for the bags.
    """
    from replay.source import open_log

    source, out = Path(source), Path(output)
    if out.suffix != ".rrd":
        msg = f"{out}: a Rerun recording's name must end in .rrd"
        raise ReplayError(msg)
    refuse_existing(out)
    if not out.parent.is_dir():
        msg = f"cannot write {out}: folder {out.parent} does not exist"
        raise ReplayError(msg)
    rr = _rerun()
    part = part_path_for(out)
    if part.exists():
        msg = f"{part} exists (a stopped export?); remove it and export again"
        raise ReplayError(msg)
    t0 = clock()
    with open_log(source) as recording:
        skipped = check_exportable(recording, source, salvage=salvage)
        stream = rr.RecordingStream(APPLICATION_ID, recording_id=source.name)
        # the export's own wall clock is not the recording's time: no log_time/log_tick
        stream.set_log_time_enabled(False)
        stream.set_log_tick_enabled(False)
        # rovlock writes the bytes itself (rerun's own file sink hangs the process after a
        # write error such as a full disk); an OSError is then ours to report and clean up
        binary = stream.binary_stream()
        logger = _Logger(rr, stream)
        try:
            with open(part, "xb") as f:
                for record in recording.records(skip_damaged=salvage):
                    logger.record(record)
                    if logger.count % 4096 == 0:
                        f.write(binary.read(flush=False) or b"")
                logger.finish()
                f.write(binary.read(flush=True, flush_timeout_sec=FLUSH_TIMEOUT_S) or b"")
            publish(part, out)
        except BaseException as exc:
            part.unlink(missing_ok=True)
            if isinstance(exc, RovlockError) or not isinstance(exc, Exception):
                raise  # ours already, or an interrupt
            detail = exc.strerror if isinstance(exc, OSError) and exc.strerror else exc
            msg = f"cannot write {out}: {detail}"
            raise ReplayError(msg, status=1) from None
    seconds = (clock() - t0) / 1e9
    size = out.stat().st_size
    return ExportResult(
        source, "rerun", out, logger.count, len(logger.entities), size, seconds, skipped
    )


def export_rerun_target(
    source: Path, target: str, out: Path, *, salvage: bool, clock: Callable[[], int]
) -> ExportResult:
    """``export_rerun`` as an entry of ``replay.export.targets.EXPORT_TARGETS``."""
    return export_rerun(source, out, clock=clock, salvage=salvage)
