"""``rovlock export --to got10k|otb|lasot``: recordings as tracking sequences.

One sequence folder per lock segment (``replay.segments``: from the lock's init frame to
its end, the frames exactly as ``rovlock replay`` runs them), named ``ACQUISITION-K``
(K = 1, 2, ... the segment); a recording without a lock segment but with the simulator's
truth is one sequence of all its frames.  The frames are the recorded JPEG bytes as they
are, or, for an H.264 recording, every frame decoded in order and written as JPEG (at
``lockctl.video.sources.JPEG_QUALITY``; ``meta_info.ini`` says so).  The boxes are the
simulator's true box (``/sim/truth``); a pool recording without truth gets the live
tracker's boxes (held between the frames it processed, absent once it failed) and its
``meta_info.ini`` says in words that they are not ground truth.

The dataset folder is written as ``OUT.part`` and renamed to ``OUT`` when complete; an
existing non-empty ``OUT`` is never written into.  Layouts: ``replay.export.seq_formats``.
"""

from __future__ import annotations

import math
import os
import shutil
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from recorder import records as R
from recorder.files import part_path_for
from replay.errors import ReplayError
from replay.export.seq_formats import LIST_FILE, META_FILE, box_line, layout, write_meta
from replay.segments import Segment
from replay.source import SessionLog, iter_frames, load_session

BoxT = tuple[float, float, float, float]
TRUTH_WORDS = "ground truth: the simulator's true box of the target (/sim/truth)"
LIVE_WORDS = (
    "NOT ground truth: the boxes are the live tracker's (/lock/track), held between "
    "the frames it processed; the recording has no truth"
)


@dataclass
class SequenceOut:
    """One sequence being written: its folder, its frames' boxes and visibility."""

    name: str  # the sequence's name (list.txt, results files)
    folder: Path  # under the staging folder while writing
    log: SessionLog
    segment: Segment | None
    boxes: list[BoxT | None] = field(default_factory=list)
    outside: list[bool] = field(default_factory=list)  # not visible: out of the frame
    cut: list[bool] = field(default_factory=list)  # the box crosses the frame's border
    first_seq: int = -1
    size: tuple[int, int] = (0, 0)


def sequence_name(log: SessionLog, segment_index: int | None) -> str:
    """``ACQUISITION-K`` for lock segment K-1 (``ACQUISITION-1`` for a whole recording);
    an imported recording keeps the name of the sequence it came from."""
    imported = (log.metadata.get("import") or {}).get("sequence")
    if imported and (segment_index or 0) == 0:
        return str(imported)
    return f"{log.acquisition}-{(segment_index or 0) + 1}"


def export_sequences(sources: list[Path], fmt: str, out: Path) -> list[SequenceOut]:
    """Write the sequences of ``sources`` into the dataset folder ``out``; see the module
    docstring.  ReplayError (nothing written) for bad input."""
    layout(fmt)  # an unknown format is refused first
    if out.exists() and (not out.is_dir() or any(out.iterdir())):
        msg = (
            f"{out} exists and is not an empty folder; it is never written into (choose another -o)"
        )
        raise ReplayError(msg)
    logs = [_checked(p) for p in sources]
    names = [sequence_name(log, i) for log in logs for i in range(max(len(log.segments), 1))]
    if len(set(names)) != len(names):
        dup = next(n for n in names if names.count(n) > 1)
        msg = f"two sequences would be named {dup}: export those recordings separately"
        raise ReplayError(msg)
    staging = part_path_for(out)
    if staging.exists():
        msg = f"{staging} exists (a stopped export?); remove it and export again"
        raise ReplayError(msg)
    done: list[SequenceOut] = []
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        staging.mkdir()
        for log in logs:
            done.extend(_write_recording(log, fmt, staging))
        (staging / LIST_FILE).write_text("".join(f"{s.name}\n" for s in done), encoding="utf-8")
        if out.exists():
            out.rmdir()  # empty (checked above)
        os.rename(staging, out)
    except BaseException as exc:
        shutil.rmtree(staging, ignore_errors=True)
        if isinstance(exc, OSError):
            msg = f"cannot write {out}: {exc.strerror or exc}; nothing was left behind"
            raise ReplayError(msg, status=1) from None
        raise
    for s in done:  # the folders' final place
        s.folder = out / s.folder.relative_to(staging)
    return done


def _checked(path: Path) -> SessionLog:
    log = load_session(path)
    if log.truncated:
        msg = (
            f"{path} is truncated (no MCAP footer); export refuses it: make it whole "
            f"first with: rovlock recover {path}"
        )
        raise ReplayError(msg)
    if log.damage:
        msg = f"{path} is damaged: {log.damage[0]}; export refuses it (rovlock info {path})"
        raise ReplayError(msg)
    if not log.segments and not log.truth:
        msg = f"{path}: no lock segment and no truth: no box to export for any frame"
        raise ReplayError(msg)
    return log


def _folder(root: Path, fmt: str, name: str) -> Path:
    if fmt == "lasot":  # CLASS/CLASS-N: the class is the acquisition
        return root / name.rsplit("-", 1)[0] / name
    return root / name


def _write_recording(log: SessionLog, fmt: str, root: Path) -> list[SequenceOut]:
    lay = layout(fmt)
    pending = sorted(log.segments, key=lambda s: s.start_seq)
    out: list[SequenceOut] = []
    cur: SequenceOut | None = None
    if not pending:  # a whole recording with truth: one sequence
        cur = _start(log, None, fmt, root)
        out.append(cur)
    for fr, img_bytes in _frames(log):
        seg = None
        while pending and pending[0].start_seq <= fr.seq:  # the rule of replay.runner
            seg = pending.pop(0)
        if seg is not None:
            cur = _start(log, seg, fmt, root)
            out.append(cur)
        elif cur is None or (
            cur.segment is not None and not cur.segment.contains(fr.seq, fr.stamp_ns)
        ):
            continue
        index = len(cur.boxes)
        suffix = ".png" if fr.fmt == "png" else ".jpg"  # an imported PNG sequence stays PNG
        path = cur.folder / lay.img_dir / lay.frame_name(index, suffix)
        path.write_bytes(img_bytes)
        if index == 0:
            cur.first_seq, cur.size = fr.seq, (fr.width, fr.height)
        _add_box(cur, fr)
    for s in out:
        _finish(s, fmt)
    return out


def _start(log: SessionLog, seg: Segment | None, fmt: str, root: Path) -> SequenceOut:
    name = sequence_name(log, seg.index if seg is not None else None)
    folder = _folder(root, fmt, name)
    (folder / layout(fmt).img_dir).mkdir(parents=True, exist_ok=True)
    return SequenceOut(name, folder, log, seg)


def _frames(log: SessionLog) -> Iterator[tuple[R.FrameRecord, bytes]]:
    """(frame, JPEG bytes): the recorded bytes, or an H.264 frame decoded and encoded."""
    decoder: Any = None
    for fr in iter_frames(log):
        if fr.fmt != "h264":
            yield fr, fr.data
            continue
        from lockctl.video.frames import H264Decoder, encode_jpeg

        decoder = decoder or H264Decoder()
        img = decoder.decode(fr.data)
        if img is None:
            msg = f"{log.name}: frame {fr.seq} did not decode; export stops (nothing written)"
            raise ReplayError(msg)
        h, w = img.shape[:2]
        yield fr._replace(width=w, height=h), encode_jpeg(img)


def _box(values: tuple[float, ...] | list[float]) -> BoxT:
    x, y, w, h = (float(v) for v in values)
    return (x, y, w, h)


def _add_box(s: SequenceOut, fr: R.FrameRecord) -> None:
    box: BoxT | None = None
    outside = False
    if s.log.truth:  # the simulator's true box where the target is in view
        t = s.log.truth.get(fr.seq)
        valid = t is not None and t.box[2] > 0 and t.box[3] > 0
        if t is not None and t.visible and valid:
            box = _box(t.box)
        else:
            outside = t is None or not valid or not _overlaps(t.box, fr.width, fr.height)
    elif not s.boxes and s.segment is not None:  # live boxes: the lock's own box first
        box = _box(tuple(s.segment.roi))
    else:  # then the live tracker's, held between the frames it processed, absent once failed
        trk = s.log.tracks.get(fr.seq)
        if trk is None:
            box = s.boxes[-1] if s.boxes else None
        elif trk.ok:
            box = _box(trk.box)
    s.boxes.append(box)
    s.outside.append(outside)
    s.cut.append(box is not None and not _inside(box, fr.width, fr.height))


def _overlaps(b: tuple[float, ...], w: int, h: int) -> bool:
    return b[0] < w and b[1] < h and b[0] + b[2] > 0 and b[1] + b[3] > 0


def _inside(b: tuple[float, ...], w: int, h: int) -> bool:
    return b[0] >= 0 and b[1] >= 0 and b[0] + b[2] <= w and b[1] + b[3] <= h


def _fps(log: SessionLog) -> float:
    fps = (log.metadata.get("video") or {}).get("fps")
    return float(fps) if isinstance(fps, int | float) and fps > 0 else math.nan


def _finish(s: SequenceOut, fmt: str) -> None:
    """The ground truth, the visibility files and ``meta_info.ini`` of one sequence."""
    lay = layout(fmt)
    lines = "".join(box_line(b, fmt) + "\n" for b in s.boxes)
    (s.folder / lay.groundtruth).write_text(lines, encoding="utf-8")
    absent = [int(b is None) for b in s.boxes]
    if fmt == "got10k":
        for name, values in (
            ("absence.label", absent),
            ("cover.label", [0 if a else 8 for a in absent]),
            ("cut_by_image.label", [int(c) for c in s.cut]),
        ):
            (s.folder / name).write_text("".join(f"{v}\n" for v in values), encoding="utf-8")
    elif fmt == "lasot":
        occluded = [int(a and not o) for a, o in zip(absent, s.outside, strict=True)]
        out_of_view = [int(a and o) for a, o in zip(absent, s.outside, strict=True)]
        (s.folder / "full_occlusion.txt").write_text(",".join(map(str, occluded)) + "\n")
        (s.folder / "out_of_view.txt").write_text(",".join(map(str, out_of_view)) + "\n")
        obj = s.log.acq_fields["object"] or "target"
        (s.folder / "nlp.txt").write_text(f"the {obj} the vehicle holds its position on\n")
    write_meta(s.folder / META_FILE, _meta(s))


def _meta(s: SequenceOut) -> dict[str, object]:
    from lockctl import __version__

    log, fields = s.log, s.log.acq_fields
    h264 = (log.camera_topic or "").endswith("video")
    from lockctl.video.frames import JPEG_QUALITY

    return {
        "object_class": fields["object"] or "target",
        "resolution": f"({s.size[0]}, {s.size[1]})",
        "acquisition": log.acquisition,
        "tracker": log.recorded_tracker,
        "disturbance": fields["disturbance"],
        "object": fields["object"],
        "fps": _fps(log),
        "frames": len(s.boxes),
        "segment": (s.segment.index + 1) if s.segment is not None else "whole recording",
        "first_frame_seq": s.first_seq,
        "source_recording": log.name,
        "frames_source": (
            f"decoded from the recorded H.264 and written as JPEG quality {JPEG_QUALITY}"
            if h264
            else "the recorded JPEG bytes as they are"
        ),
        "boxes": TRUTH_WORDS if log.truth else LIVE_WORDS,
        "rovlock_version": __version__,
    }
