"""The manifest row of one recording of a dataset folder (``replay.dataset.index``).

``summarize(folder, path)`` opens the recording once and fills ``MANIFEST_COLUMNS``: its
acquisition fields (from the name, which must agree with the session metadata:
``name_mismatch``), sha256 and size, duration, frames, lock segments and the live run's
result (``live_result``: the verdict, system and tracker, with the old criterion's FAIL
beside it, and the median position and yaw errors, judged from what was recorded with
replay's own functions; no tracker is re-run).
"""

from __future__ import annotations

import hashlib
from pathlib import Path
from typing import Any

from recorder.errors import RecorderError
from recorder.naming import SUFFIX
from replay.dataset.live_verdict import live_verdict
from replay.errors import ReplayError
from replay.verdict import without_truth

MANIFEST_COLUMNS = (
    "file",
    "acquisition",
    "experiment",
    "disturbance",
    "object",
    "tracker",
    "repeat",
    "simulator",
    "schema_version",
    "sha256",
    "bytes",
    "start_ns",
    "duration_s",
    "frames",
    "camera_topic",
    "lock_segments",
    "processed_frames",
    "fail",
    "fail_reason",
    "first_failed_frame",
    "verdict",
    "tracker_fail",
    "tracker_fail_reason",
    "stop_class",
    "criterion_fail",
    "criterion_fail_reason",
    "median_position_error_px",
    "median_yaw_error_rad",
    "drops",
    "note",
    "operator",
    "discarded",
)


def sha256_file(path: Path, block: int = 1 << 20) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        while chunk := f.read(block):
            h.update(chunk)
    return h.hexdigest()


def rel_path(folder: Path, path: Path) -> str:
    return path.relative_to(folder).as_posix()


def name_mismatch(path: Path, metadata: dict[str, Any]) -> str:
    """ "" when the file's name says the experiment its session metadata says, else what
    differs (a recording copied or renamed under another experiment's name).  The repeat
    number is not compared: the writer may take the next free ``-rN`` at creation."""
    from recorder.naming import parse_name

    acq = metadata.get("acquisition")
    if not isinstance(acq, dict):
        return ""
    try:
        named = parse_name(path.name)
    except RecorderError:
        return ""  # a name outside the scheme is reported as that
    diffs = [
        f"{k} {getattr(named, k)!r} (recorded: {acq[k]!r})"
        for k in ("disturbance", "object", "tracker")
        if k in acq and str(acq[k]) != str(getattr(named, k))
    ]
    if not diffs:
        return ""
    recorded = f" {acq['name']}" if acq.get("name") else ""
    return (
        f"the name does not match its session metadata (recorded as{recorded}): "
        f"the name says {', '.join(diffs)}"
    )


def _frame_size(rec: Any, camera: str) -> tuple[int, int]:
    from recorder.read.reader import jpeg_size

    w, h = rec.video_size()
    if w and h:
        return w, h
    if camera == "/camera/image/compressed":
        for m in rec.raw([camera]):
            w, h = jpeg_size(bytes(rec.deserialize(m.data, m.typename).data))
            break
    return (w, h) if w and h else (640, 480)


def live_result(log: Any, frame_size: tuple[int, int]) -> dict[str, Any]:
    """The verdict (``replay.dataset.live_verdict``), the old criterion's FAIL and the
    median errors of the recorded run of a ``replay.source.SessionLog``."""
    import numpy as np

    from lockctl.geometry import Box
    from replay import metrics as M
    from replay.criterion import FailCriterion, FailureJudge, judge_step

    cfg = log.failure_config
    if cfg is not None:
        from lockctl.core.failure import FailureConfig

        cfg = {k: v for k, v in cfg.items() if k in FailureConfig.__dataclass_fields__}
    first: tuple[int, str] | None = None
    judged_stop: tuple[int, str] | None = None  # the live detector's, on the recorded boxes
    dx: list[float] = []
    dy: list[float] = []
    dyaw: list[float] = []
    processed = 0
    for seg in log.segments:
        judge = FailureJudge(
            frame_size[0], frame_size[1], FailCriterion(), cfg, tracker=seg.tracker
        )
        judge.reset(seg.roi)
        for seq in sorted(log.tracks):
            track = log.tracks[seq]
            if not seg.contains(seq, track.stamp_ns):
                continue
            processed += 1
            box = Box(*track.raw_box)
            dev = log.deviations.get(seq)
            if dev is not None:
                ex, ey, eyaw = dev.dx, dev.dy, dev.dyaw
            else:  # a frame the controller did not use: the same quantities from the box
                ex, ey = seg.roi.cx - box.cx, seg.roi.cy - box.cy
                eyaw = log.yaw_error(seq, track.stamp_ns, seg.ref_yaw)
            dx.append(ex)
            dy.append(ey)
            dyaw.append(abs(eyaw))
            truth = log.truth.get(seq)
            tbox = Box(*truth.box) if truth is not None and truth.visible else None
            err = float(M.position_error([ex], [ey])[0])
            step = judge_step(
                judge,
                track.stamp_ns,
                track.tracker_ok,
                box,
                tbox if tbox is not None and tbox.is_valid() else None,
                position_error=err,
            )
            if step.stop and judged_stop is None:
                judged_stop = (seq, step.stop)
            reason = step.reason
            if reason:
                first = first or (seq, reason)
                break  # as live: a failure ends the tracking of its segment
    pos = M.position_error(np.asarray(dx), np.asarray(dy))
    # the verdict (replay.verdict), as the bench and replay give it: from the truth when the
    # recording has it, else the stop or the error rule; the old criterion FAIL beside it
    verdict = live_verdict(log, log.acq_fields["object"], judged_stop) or without_truth(first)
    return {
        "processed_frames": processed,
        "fail": verdict.system_fail,
        "fail_reason": verdict.system_reason,
        "first_failed_frame": verdict.system_frame,
        "verdict": verdict.kind,
        "tracker_fail": verdict.tracker_fail,
        "tracker_fail_reason": verdict.tracker_reason,
        "stop_class": verdict.stop_class,
        "criterion_fail": first is not None,
        "criterion_fail_reason": first[1] if first else "",
        "median_position_error_px": M.nan_stat(pos, "median"),
        "median_yaw_error_rad": M.nan_stat(np.asarray(dyaw, dtype=float), "median"),
    }


def summarize(folder: Path, path: Path) -> dict[str, Any]:
    """The manifest row of one recording."""
    from recorder.naming import parse_name
    from replay.source import CAMERA_TOPICS, load_session

    rel = rel_path(folder, path)
    row: dict[str, Any] = {c: None for c in MANIFEST_COLUMNS}
    row.update(file=rel, acquisition=path.name.removesuffix(SUFFIX), note="")
    notes: list[str] = []
    try:
        acq = parse_name(path.name)
        row.update(
            disturbance=acq.disturbance,
            object=acq.object,
            tracker=acq.tracker,
            repeat=acq.repeat,
            experiment=f"{acq.disturbance}-disturb-{acq.object}",
        )
    except RecorderError as exc:
        notes.append(str(exc))
    from replay.source import open_log

    try:
        with open_log(path) as rec:
            if rec.truncated:
                msg = f"{rel} is incomplete (no MCAP footer): run rovlock recover {rel} first"
                raise ReplayError(msg)
            mismatch = name_mismatch(path, rec.metadata)
            if mismatch:  # a manifest would publish it under a false name
                msg = (
                    f"{rel}: {mismatch}; index refuses it (give it back its recorded "
                    "name, or remove it)"
                )
                raise ReplayError(msg, status=1)
            damage = rec.verify()  # every chunk's CRC and header, the data section's CRC
            if damage:  # a manifest would publish frames, counts and results it cannot hold
                more = f" (and {len(damage) - 1} more)" if len(damage) > 1 else ""
                msg = (
                    f"{rel} is damaged: {damage[0].describe(rec.start_ns)}{more}; index "
                    f"refuses it (salvage what is intact with: rovlock recover {rel} -o "
                    "ANOTHER/FOLDER/NAME.mcap, then index that; or remove it)"
                )
                raise ReplayError(msg, status=1)
            camera = next((t for t in CAMERA_TOPICS if t in rec.topics), "")
            size = _frame_size(rec, camera) if camera else (640, 480)
            stats = rec.all_metadata.get("rovlock.stats", {})
            row.update(
                simulator="/sim/truth" in rec.topics,
                schema_version=str(rec.metadata.get("schema_version", "")),
                start_ns=rec.start_ns,
                duration_s=(rec.end_ns - rec.start_ns) / 1e9,
                camera_topic=camera,
                frames=rec.topics.get(camera, ("", 0))[1] if camera else 0,
                drops=int(stats.get("drops", 0) or 0),
                operator=str((rec.metadata.get("operator") or {}).get("name") or "").strip(),
            )
    except RecorderError as exc:
        msg = f"{rel}: {exc}"
        raise ReplayError(msg) from None
    if camera:
        log = load_session(path)
        row["lock_segments"] = len(log.segments)
        row.update(live_result(log, size))
        notes.extend(log.notes)
    else:
        row.update(lock_segments=0, processed_frames=0, fail=False, criterion_fail=False)
        notes.append("no camera topic")
    from replay.discarded import discarded_in

    row["discarded"] = path.name in discarded_in(path.parent)  # the verdict card's discard
    row["sha256"] = sha256_file(path)
    row["bytes"] = path.stat().st_size
    row["note"] = "; ".join(dict.fromkeys(notes))
    return row
