"""What replay needs of one recording: its lock segments, live outputs and frames.

A recording is read twice through ``recorder.read.reader.open_recording``: once for the
small topics (events, tracks, deviations, truth, attitude), kept in memory, and
once streaming the camera topic, so a long session never sits in memory whole.
Its lock segments are cut from the events by ``replay.segments.lock_segments``.
"""

from __future__ import annotations

import functools
import math
import os
from collections.abc import Generator
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from recorder import records as R
from recorder.errors import DamagedError, RecorderError
from recorder.formats import CAMERA_TOPICS
from recorder.naming import PART_SUFFIX, SUFFIX, finished_name, parse_name, recording_stem
from replay.errors import ReplayError
from replay.segments import Segment, lock_segments

if TYPE_CHECKING:
    from recorder.read.reader import Recording

SIDE_TOPICS = ("/lock/event", "/lock/track", "/lock/deviation", "/sim/truth")
#: the start of a note about a damaged part left out of a run (``damaged_text``)
DAMAGED_NOTE = "DAMAGED"


@dataclass
class SessionLog:
    """The small topics of a recording, indexed by frame_seq, and what it is."""

    path: Path
    metadata: dict[str, Any]
    truncated: bool
    stopped: str  # why a truncated read stopped ("" when it read to the end)
    camera_topic: str
    frames: int  # camera messages counted in the file
    segments: list[Segment]
    tracks: dict[int, R.TrackRecord]
    deviations: dict[int, R.DeviationRecord]
    truth: dict[int, R.TruthRecord]
    failure_config: dict[str, Any] | None
    notes: list[str] = field(default_factory=list)
    #: the damaged parts of the recording read so far, one line each (left out of the run)
    damage: list[str] = field(default_factory=list)
    has_imu: bool = False
    #: the /lock/event records in recorded order (lock_start, track_lost, track_coast, ...)
    events: list[R.EventRecord] = field(default_factory=list)
    _imu: tuple[np.ndarray, np.ndarray] | None = None

    @property
    def imu_stamps(self) -> np.ndarray:
        return self._attitude()[0]

    @property
    def imu_yaw(self) -> np.ndarray:
        return self._attitude()[1]

    def _attitude(self) -> tuple[np.ndarray, np.ndarray]:
        """The recorded yaw over time, read on first use: a frame the live tracker
        processed has its dYaw in /lock/deviation, so most replays never need it."""
        if self._imu is None:
            imu: list[tuple[int, float]] = []
            if self.has_imu:
                with open_log(self.path) as rec:
                    try:
                        for r in rec.records(["/vehicle/imu"], skip_damaged=True):
                            if isinstance(r, R.ImuRecord):
                                imu.append((r.stamp_ns, r.yaw))
                    except Exception as exc:  # noqa: BLE001 - corrupt data: say so
                        self.notes.append(f"attitude stopped early: {_reason(exc)}")
            imu.sort()
            self._imu = (
                np.array([t for t, _ in imu], dtype=np.int64),
                np.array([y for _, y in imu], dtype=float),
            )
        return self._imu

    @property
    def name(self) -> str:
        return self.path.name

    @property
    def acquisition(self) -> str:
        stem = recording_stem(self.path.name)
        return self.path.stem if stem is None else stem

    @property
    def recorded_tracker(self) -> str:
        trk = self.metadata.get("tracker") or {}
        if isinstance(trk, dict) and trk.get("name"):
            return str(trk["name"])
        return self.segments[0].tracker if self.segments else ""

    @property
    def acq_fields(self) -> dict[str, Any]:
        """disturbance, object, repeat and the experiment (the paper's table row)."""
        acq = self.metadata.get("acquisition") or {}
        dist, obj, rep = acq.get("disturbance"), acq.get("object"), acq.get("repeat", 1)
        if not (dist and obj):
            try:
                parsed = parse_name(self.acquisition + SUFFIX)
                dist, obj, rep = parsed.disturbance, parsed.object, parsed.repeat
            except RecorderError:
                return {
                    "disturbance": "",
                    "object": "",
                    "repeat": 1,
                    "experiment": self.acquisition,
                }
        return {
            "disturbance": dist,
            "object": obj,
            "repeat": int(rep or 1),
            "experiment": f"{dist}-disturb-{obj}",
        }

    def displacement_m(self, seqs: np.ndarray, lock_seqs: np.ndarray) -> np.ndarray:
        """The vehicle's true displacement (m, the simulator's truth) at each frame of
        ``seqs`` from where it was at the lock frame of ``lock_seqs`` (the frame each
        segment locked on): what the bench measures as ``true_position_error_m``
        (replay.bench.rows.frame_row) and the verdict's ``displaced`` judges.  NaN where
        either frame has no truth."""
        out = np.full(len(seqs), np.nan)
        for i, (seq, lock) in enumerate(zip(seqs, lock_seqs, strict=True)):
            at, at_lock = self.truth.get(int(seq)), self.truth.get(int(lock))
            if at is not None and at_lock is not None:
                out[i] = math.sqrt(
                    (at.x - at_lock.x) ** 2 + (at.y - at_lock.y) ** 2 + (at.z - at_lock.z) ** 2
                )
        return out

    def yaw_error(self, seq: int, stamp_ns: int, ref_yaw: float) -> float:
        """The recorded yaw deviation at a frame: the live one where it was computed,
        else the newest attitude at the frame's stamp minus the reference yaw."""
        dev = self.deviations.get(seq)
        if dev is not None:
            return float(dev.dyaw)
        if self.imu_stamps.size == 0:
            return math.nan
        i = int(np.searchsorted(self.imu_stamps, stamp_ns, side="right")) - 1
        yaw = float(self.imu_yaw[max(i, 0)])
        return math.remainder(yaw - ref_yaw, 2 * math.pi)


def _reason(exc: BaseException) -> str:
    """One line for a read error (ours say it all; others get their type)."""
    text = str(exc).splitlines()[0] if str(exc) else ""
    return text if isinstance(exc, RecorderError) else f"{type(exc).__name__}: {text}"


def shown(path: str | os.PathLike[str]) -> str:
    """A path as text that can always be printed and written: bytes that are not UTF-8
    appear as ``\\xff`` escapes."""
    return os.fsencode(path).decode("utf-8", "backslashreplace")


def check_utf8_name(path: str | os.PathLike[str], what: str) -> None:
    """One-line ReplayError (exit 2) when ``path`` has a file or folder name that is not
    UTF-8: results, manifests and reports name their files in UTF-8 text (JSON, CSV,
    Parquet), so such a name cannot go into them; the fix is to rename it."""
    try:
        os.fsencode(path).decode("utf-8")
    except UnicodeDecodeError:
        msg = (
            f"{what} {shown(path)} has a name that is not UTF-8; results and manifests "
            "name their files in UTF-8 text: rename it (e.g. with convmv or mv) and run again"
        )
        raise ReplayError(msg) from None


def find_recordings(paths: list[str | Path]) -> tuple[list[Path], list[str]]:
    """The recordings named by files and folders (folders: ``*.mcap`` and ``*.mcap.part``
    not yet recovered), and notes on what was left out.  ReplayError for a bad path."""
    found: list[Path] = []
    notes: list[str] = []
    for p in map(Path, paths):
        if p.is_dir():
            inside = sorted(q for q in p.iterdir() if q.is_file() and q.name.endswith(SUFFIX))
            parts = sorted(q for q in p.iterdir() if q.name.endswith(PART_SUFFIX))
            for q in parts:
                final = finished_name(q.name)
                if q.with_name(final).exists():
                    notes.append(f"{q.name} left out: {final} exists beside it")
                else:
                    inside.append(q)
            if not inside:
                msg = f"{p}: no recordings (*.mcap) in this folder"
                raise ReplayError(msg)
            found.extend(sorted(inside))
        elif p.is_file():
            found.append(p)
        elif p.exists():
            msg = f"{p}: not a file or folder"
            raise ReplayError(msg)
        else:
            msg = f"{p}: no such file or folder"
            raise ReplayError(msg)
    seen: set[Path] = set()
    unique = []
    for f in found:
        key = f.resolve()
        if key not in seen:
            seen.add(key)
            unique.append(f)
    return unique, notes


def open_log(path: str | os.PathLike[str]) -> Recording:
    """Open a recording file (a session log) through the one reading path,
    ``recorder.read.reader.open_recording``; ReplayError with the reader's one-line reason when it
    cannot (replay, export and the dataset tools all open recordings here).  Not
    ``lockctl.video.sources.open_source``, which opens a live video URL."""
    from recorder.read.reader import open_recording

    try:
        return open_recording(path)
    except DamagedError:
        raise  # the one damage error, whoever reads the file
    except RecorderError as exc:
        msg = str(exc)
        raise ReplayError(msg) from None
    except OSError as exc:
        msg = f"cannot read {path}: {exc.strerror or exc}"
        raise ReplayError(msg) from None


def load_session(path: str | Path) -> SessionLog:
    """Read the small topics of a recording; ReplayError with one line when it cannot."""
    path = Path(path)
    with open_log(path) as rec:
        topics = rec.topics
        camera = next((t for t in CAMERA_TOPICS if t in topics), "")
        notes: list[str] = []
        events: list[R.EventRecord] = []
        tracks: dict[int, R.TrackRecord] = {}
        deviations: dict[int, R.DeviationRecord] = {}
        truth: dict[int, R.TruthRecord] = {}
        try:
            for r in rec.records([t for t in SIDE_TOPICS if t in topics], skip_damaged=True):
                if isinstance(r, R.EventRecord):
                    events.append(r)
                elif isinstance(r, R.TrackRecord):
                    tracks[r.frame_seq] = r
                elif isinstance(r, R.DeviationRecord):
                    deviations[r.frame_seq] = r
                elif isinstance(r, R.TruthRecord):
                    truth[r.frame_seq] = r
        except Exception as exc:  # noqa: BLE001 - corrupt data: keep what was read, say so
            notes.append(f"read stopped early: {_reason(exc)}")
        metadata = dict(rec.metadata)
        truncated = bool(rec.truncated)
        stopped = str(getattr(rec, "stopped", "") or "")
        frames = topics.get(camera, ("", 0))[1] if camera else 0
        damage = damage_lines(rec)
    if not camera:
        msg = f"{path.name}: no camera topic ({' or '.join(CAMERA_TOPICS)}): nothing to replay"
        raise ReplayError(msg)
    segments = lock_segments(events, metadata, deviations, notes)
    if not segments and damage:  # the lock_start may be in a damaged part: say so
        notes.append("no lock_start event could be read (the recording is damaged)")
    elif not segments:
        notes.append("no lock_start event: nothing was locked in this recording")
    notes.extend(f"{DAMAGED_NOTE} {d}: left out" for d in damage)
    if truncated:
        notes.append(
            "truncated recording: replayed what could be read"
            + (f" ({stopped})" if stopped else "")
        )
    trk = metadata.get("tracker") or {}
    failure = trk.get("failure") if isinstance(trk, dict) else None
    return SessionLog(
        path=path,
        metadata=metadata,
        truncated=truncated,
        stopped=stopped,
        camera_topic=camera,
        frames=int(frames),
        segments=segments,
        tracks=tracks,
        deviations=deviations,
        truth=truth,
        damage=damage,
        has_imu="/vehicle/imu" in topics,
        events=events,
        failure_config=failure if isinstance(failure, dict) else None,
        notes=notes,
    )


def iter_frames(log: SessionLog, notes: list[str] | None = None) -> Generator[R.FrameRecord]:
    """The camera frames in recorded order; a read error ends the stream with a note
    (appended to ``notes``, default ``log.notes``)."""
    for fr, _after in iter_frames_marked(log, notes):
        yield fr


def iter_frames_marked(
    log: SessionLog, notes: list[str] | None = None
) -> Generator[tuple[R.FrameRecord, bool]]:
    """``iter_frames`` with, for each frame, whether frames before it may be missing
    for damage: the recording is damaged (found so far, or at open by its data-section
    CRC) and it is the first frame read or its number does not follow the last one's.
    An H.264 frame then decodes without its reference frames until the next keyframe."""
    out = log.notes if notes is None else notes
    with open_log(log.path) as rec:
        try:
            last: int | None = None
            for r in rec.records([log.camera_topic], skip_damaged=True):
                if isinstance(r, R.FrameRecord):
                    after = bool(rec.damage) and (last is None or r.seq != last + 1)
                    last = r.seq
                    yield r, after
        except Exception as exc:  # noqa: BLE001 - corrupt data: keep what was read, say so
            out.append(f"frames stopped early: {_reason(exc)}")
        finally:  # frames of damaged chunks were left out: the run says which
            out.extend(
                f"{DAMAGED_NOTE} {d}: left out" for d in damage_lines(rec) if d not in log.damage
            )


def damage_lines(rec: Any) -> list[str]:
    """The damaged parts a recording's reads found, one line each."""
    return [d.describe(rec.start_ns) for d in rec.damage]


def damaged_text(notes: list[str]) -> str:
    """The ``damaged`` column of a run: its damage notes, without the prefix."""
    lines = [
        n[len(DAMAGED_NOTE) :].strip().removesuffix(": left out")
        for n in notes
        if n.startswith(DAMAGED_NOTE)
    ]
    return "; ".join(dict.fromkeys(lines))


@functools.lru_cache(maxsize=4)
def _cached(path: str, mtime_ns: int, size: int) -> SessionLog:
    return load_session(path)


def load_session_cached(path: str | Path) -> SessionLog:
    """``load_session`` remembered per process for a few files (same path, size and
    mtime): replaying seven trackers on one file in one process reads its small topics
    once.  Treat the result as read-only."""
    p = Path(path)
    try:
        st = p.stat()
    except OSError:
        return load_session(p)  # the one-line error for a missing file
    return _cached(str(p), st.st_mtime_ns, st.st_size)
