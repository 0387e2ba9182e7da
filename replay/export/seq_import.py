"""``rovlock import``: tracking sequences (OTB, GOT-10k, LaSOT folders) as recordings.

A checked sequence (``replay.export.seq_read``) becomes one MCAP recording of rovlock's
schema that ``rovlock replay``, ``info`` and ``dataset index/check`` read like any other:

- every image file's bytes as they are: JPEG on ``/camera/image/compressed``; a PNG
  sequence on the same topic with ``format: png`` (``sensor_msgs/CompressedImage`` says
  the encoding; nothing is re-encoded);
- frame ``i`` stamped ``START_NS + i / fps`` (``--fps``, default 30);
- the ground truth on ``/sim/truth`` (``rovlock_msgs/SimTruth``: the box and whether the
  target is in view; the pose fields are 0): the truth replay scores against;
- one lock segment: ``lock_start`` on frame 0 with the first ground-truth box as the ROI
  (and deviation reference), ``lock_stop`` on the last frame;
- session metadata with an ``import`` object: format, source folder, sequence name,
  ground-truth file and its sha256, frames, fps.

The recording's name is the acquisition its ``meta_info.ini`` names (a rovlock export),
else the folder's name where it follows the scheme (with or without an export's ``-K``
segment suffix), else ``no-disturb-CODE-imported.mcap`` where CODE is the folder's name in
lowercase letters and digits (at most 32; ``seq`` when none is left): the scheme's
disturbance ``no`` stands for "not known" there, and the tracker ``imported`` for "no
tracker made it".  Two sequences of one import with the same name get repeats
(``-r2``...).  An existing recording is never overwritten: the import is refused before
anything is written.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from recorder import records as R
from recorder.errors import RecorderError
from recorder.naming import IMPORTED, SUFFIX, AcquisitionName, parse_name
from replay.errors import ReplayError
from replay.export.seq_read import Sequence, read_sequence, sequence_folders

#: frame 0's stamp (1 s after the epoch: a stamp of 0 reads as "none" in places)
START_NS = 1_000_000_000
#: the tracker field of an imported sequence's name: no tracker made it
DEFAULT_FPS = 30.0


@dataclass(frozen=True)
class ImportResult:
    sequence: Sequence
    output: Path
    frames: int
    truth: bool


def acquisition_for(seq: Sequence) -> AcquisitionName:
    """The recording's acquisition name; see the module docstring."""
    said = seq.meta.get("acquisition", "")
    for stem in (said, seq.name, re.sub(r"-[0-9]+$", "", seq.name)):
        if not stem:
            continue
        try:
            return parse_name(stem + SUFFIX)
        except RecorderError:
            continue
    code = re.sub(r"[^a-z0-9]", "", seq.name.lower())[:32] or "seq"
    return AcquisitionName("no", code, IMPORTED)


def plan(paths: list[Path], fmt: str, out: Path) -> list[tuple[Sequence, Path]]:
    """Every sequence read and checked, each with its output path; ReplayError (one line)
    before anything is written."""
    if out.exists() and not out.is_dir():
        msg = f"{out}: exists and is not a folder"
        raise ReplayError(msg)
    seqs = [read_sequence(folder, fmt) for folder in sequence_folders(paths)]
    taken: set[str] = set()
    planned: list[tuple[Sequence, Path]] = []
    for seq in seqs:
        acq = acquisition_for(seq)
        while acq.filename in taken:
            acq = acq.with_repeat(acq.repeat + 1)
        taken.add(acq.filename)
        target = out / acq.filename
        for p in (target, target.with_name(acq.part_filename)):
            if p.exists():
                msg = f"{p} exists already; it is never overwritten (choose another -o)"
                raise ReplayError(msg)
        planned.append((seq, target))
    return planned


def import_sequences(
    paths: list[Path], out: Path, *, fmt: str = "auto", fps: float = DEFAULT_FPS
) -> list[ImportResult]:
    """Import the sequence folders ``paths`` into recordings in ``out``."""
    if not (math.isfinite(fps) and fps > 0):
        msg = f"--fps must be a positive number, got {fps}"
        raise ReplayError(msg)
    planned = plan(paths, fmt, out)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        msg = f"cannot create {out}: {exc.strerror or exc}"
        raise ReplayError(msg) from None
    return [write_recording(seq, target, fps) for seq, target in planned]


def metadata(seq: Sequence, acq: AcquisitionName, fps: float) -> dict[str, Any]:
    import platform

    from lockctl.core.control import DEFAULT_GAINS
    from lockctl.metadata import software
    from recorder.typestore import SCHEMA_VERSION

    w, h = seq.size
    return {
        "schema_version": SCHEMA_VERSION,
        "acquisition": {
            "name": acq.filename,
            "disturbance": acq.disturbance,
            "object": acq.object,
            "tracker": acq.tracker,
            "repeat": acq.repeat,
        },
        "object": {"code": acq.object, "description": seq.meta.get("object_class", seq.name)},
        "disturbance": {
            "kind": acq.disturbance,
            "severity": None,
            "description": f"imported {seq.fmt} sequence {seq.name}",
        },
        "tracker": {"name": acq.tracker, "params": {}, "seeds": {}},
        "gains": DEFAULT_GAINS.to_dict(),
        "software": software(),
        "video": {
            "source": str(seq.folder),
            "format": seq.image_fmt,
            "width": int(w),
            "height": int(h),
            "fps": float(fps),
            "jpeg_quality": None,
        },
        "working_size": None,
        "simulator": None,
        "started_ns": START_NS,
        "host": platform.node(),
        "bench": None,
        "import": {
            "format": seq.fmt,
            "source": str(seq.folder.resolve()),
            "sequence": seq.name,
            "groundtruth": seq.groundtruth.name,
            "groundtruth_sha256": seq.sha256,
            "frames": len(seq.images),
            "fps": float(fps),
            "images": f"the {seq.image_fmt.upper()} files' bytes as they are",
            "truth": (
                "the sequence's ground truth, one box a frame"
                if seq.boxes is not None
                else "none: the ground truth has the first frame's box only"
            ),
            "meta_info": dict(seq.meta),
        },
    }


def write_recording(seq: Sequence, target: Path, fps: float) -> ImportResult:
    """One sequence into ``target`` (written as ``.part``, removed on any failure)."""
    from lockctl.core.lock_records import event
    from recorder.writer import SessionWriter

    acq = parse_name(target.name)
    frame_ns = 1e9 / fps
    now = [START_NS]
    writer = SessionWriter(
        target,
        metadata=metadata(seq, acq, fps),
        config_text=f"# rovlock import {seq.fmt} {seq.folder}\n",
        clock=lambda: now[0],
        chunk_by_log_time=True,
    )
    n = len(seq.images)
    w, h = seq.size
    try:
        writer.open()
        for i, path in enumerate(seq.images):
            stamp = START_NS + round(i * frame_ns)
            now[0] = stamp
            _submit(writer, R.FrameRecord(i, stamp, seq.image_fmt, path.read_bytes(), w, h))
            if seq.boxes is not None:
                box = seq.boxes[i]
                shown = box if box is not None else (math.nan,) * 4
                truth = R.TruthRecord(stamp, i, 0, 0, 0, 0, 0, 0, box is not None, shown, "")
                _submit(writer, truth)
            if i == 0:
                detail = {
                    "roi": list(seq.init),
                    "ref_box": list(seq.init),
                    "ref_source": "groundtruth",
                    "tracker": acq.tracker,
                    "params": {},
                    "seeds": {},
                    "ref_yaw": 0.0,
                    "working_size": None,
                }
                _submit(writer, event(stamp, "lock_start", 0, **detail))
        _submit(writer, event(now[0], "lock_stop", n - 1, reason="end of sequence", was="locked"))
        writer.finish()
    except BaseException as exc:
        _discard(writer)
        if isinstance(exc, RecorderError):
            raise ReplayError(str(exc), status=getattr(exc, "status", 2)) from None
        if isinstance(exc, OSError):
            msg = f"cannot import {seq.folder} into {target}: {exc.strerror or exc}"
            raise ReplayError(msg, status=1) from None
        raise
    return ImportResult(seq, target, n, seq.boxes is not None)


#: records waiting in the writer's queue before the import waits for it (backpressure:
#: the writer never drops, and a long sequence never sits in memory whole)
QUEUED_MAX = 128


def _submit(writer: Any, record: R.Record) -> None:
    import time

    while writer.stats.queued >= QUEUED_MAX and writer.error is None:
        time.sleep(0.0005)
    if not writer.submit(record):
        error = writer.error
        msg = f"{writer.path.name}: the writer refused a record ({error or 'queue full'})"
        raise ReplayError(msg, status=1)


def _discard(writer: Any) -> None:
    """Stop the writer and remove what it wrote: a failed import leaves nothing."""
    try:
        writer.finish(timeout=10)
    except Exception:  # noqa: BLE001 - the first error is the one reported
        pass
    left = writer.on_disk  # the .part, or the file finish() just published: ours either way
    if left is not None:
        left.unlink(missing_ok=True)
