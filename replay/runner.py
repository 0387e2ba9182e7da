"""One replay run: one tracker on one recording at one pace -> per-frame rows + a summary.

Each lock segment (``replay.source``) is re-run from its recorded reference box on
its first frame, on frames decoded exactly as they were live (``decode_jpeg`` or
one ``H264Decoder`` fed every frame in order) and with the live tracker step itself
(``lockctl.core.tracking``: ``start_lock`` on the recorded ROI and working size, then
``TrackerRun.update``, which resizes, times the update and scales the box back), the
recorded parameters and seed when the tracker is the recorded one.  Hence
``--pace recorded`` with the recorded tracker gives the live boxes bit for bit.  The
deviation reference is the recorded ``ref_box`` for the recorded tracker, else the
live rule applied to the tracker replayed (``start_lock``).

Paces (which frames of a segment the tracker processes):

- ``recorded``: the frames the live tracker processed (those with a ``/lock/track``);
- ``every``: every frame;
- ``realtime``: as the tracker's measured speed would have allowed at the recorded
  frame times (VOT's realtime protocol; ``lockctl.core.newest_frame``, the rule the bench's
  closed loop applies in virtual time): when busy until ``t``, the next frame it takes
  is the newest frame stamped at or before ``t`` (or the next one to arrive); skipped
  frames keep the last box and are *counted* in the statistics.

For ``recorded`` and ``every`` the statistics use the processed frames.  As live, a
failure (``replay.criterion``) ends the tracking of its segment; with VOT-style
re-initialisation (``FailCriterion.reinit``) the tracker starts again
``reinit_skip`` frames later on the reference box (the true box, else the live box).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, NamedTuple

import cv2
import numpy as np
import pandas as pd

from lockctl.core.newest_frame import NewestFrame
from lockctl.core.tracking import FIRST_UPDATE_PROBE, TrackerRun, start_lock
from lockctl.errors import LockctlError
from lockctl.geometry import Box
from recorder import records as R
from recorder.naming import IMPORTED
from replay.criterion import FailCriterion, FailureJudge, judge_step
from replay.errors import ReplayError
from replay.prefetch import AheadFrame, decode, frames_ahead
from replay.run_table import columns, frame_table, summary_row
from replay.source import Segment, SessionLog, load_session_cached

PACES = ("recorded", "every", "realtime")
#: why "recorded" cannot replay an imported recording (the CLI leaves it out with this)
NO_RECORDED_TRACKER = (
    "its boxes were imported (rovlock import), no tracker made them: 'recorded' cannot "
    "re-run it; name trackers (--trackers mosse,kcf or all)"
)
#: frames read and decoded ahead in a thread (0: in line, no thread); perf/perf_replay.py
READ_AHEAD = 8
NAN4 = (math.nan,) * 4


@dataclass(frozen=True)
class Job:
    """One run; picklable, so the process pool and Dask ship it as it is."""

    path: str
    tracker: str  # a name of lockctl.trackers.opencv.ALL_TRACKERS, or "recorded"
    pace: str = "recorded"
    criterion: FailCriterion = field(default_factory=FailCriterion)
    #: ``--tracker-param`` (key, value) pairs: the tracker's parameters instead of the recorded
    params: tuple[tuple[str, Any], ...] = ()
    #: ``--tracker-deadline``: each update's deadline (None: the recorded one, else the default)
    deadline_s: float | None = None


class RunResult(NamedTuple):
    row: dict[str, Any]  # one summary row (replay.report.tables.SUMMARY_COLUMNS + timing)
    frames: pd.DataFrame  # per-frame rows (see FRAME_COLUMNS in docs/replay.md)


def _image(af: AheadFrame) -> np.ndarray | None:
    """The frame's decode: done ahead by the reader thread, else now (JPEG only)."""
    return af.image if af.decoded else decode(af.frame)


class _SegmentRun:
    """The tracker of one segment and its bookkeeping."""

    def __init__(self, seg: Segment, name: str, recorded: bool) -> None:
        self.seg = seg
        self.name = name
        self.recorded = recorded  # the recorded tracker: its recorded params
        self.tracker: TrackerRun | None = None
        self.judge: FailureJudge | None = None
        self.box: Box | None = None  # last raw box, camera pixels
        self.stopped = False  # failed (without re-initialisation)
        self.wait = -1  # frames left before re-initialising; -1 when not waiting
        self.newest = NewestFrame(0)  # --pace realtime: when the tracker is free again
        self.ref = seg.roi  # the deviation reference (lockctl.core.tracking.start_lock)


def _deadline(recorded: Any) -> float:
    """The recording's update deadline when it has a usable one, else the default."""
    from lockctl.trackers.isolation import DEADLINE_S, check_deadline

    try:
        return check_deadline(recorded) if recorded is not None else DEADLINE_S
    except LockctlError:
        return DEADLINE_S


def _truth_box(t: R.TruthRecord | None) -> Box | None:
    if t is None or not t.visible:
        return None
    b = Box(*t.box)
    return b if b.is_valid() else None


class Runner:
    """Runs a Job; ``run()`` returns a RunResult.  ``progress(n)`` gets frame counts."""

    def __init__(
        self,
        job: Job,
        progress: Callable[[int], None] | None = None,
        *,
        perf: Callable[[], int] = time.perf_counter_ns,
        read_ahead: int = READ_AHEAD,
    ) -> None:
        from lockctl.trackers.registry import recorded_spec, resolve, resolve_recorded

        if job.pace not in PACES:
            msg = f"unknown pace {job.pace!r}: choose one of {', '.join(PACES)}"
            raise ReplayError(msg)
        self.job = job
        self.log: SessionLog = load_session_cached(job.path)
        # a plugin is imported here, in the worker, by its spec (lockctl.trackers.registry)
        spec = self.log.recorded_tracker if job.tracker == "recorded" else job.tracker
        if job.tracker == "recorded" and spec == IMPORTED:
            raise ReplayError(f"{self.log.name}: {NO_RECORDED_TRACKER}")
        try:
            meta_trk = self.log.metadata.get("tracker")
            if spec != "truth" and (job.tracker == "recorded" or spec == recorded_spec(meta_trk)):
                spec = resolve_recorded(meta_trk, spec).spec
            name = spec if spec == "truth" else resolve(spec).name
        except LockctlError as exc:
            raise ReplayError(str(exc)) from None
        if name == "truth" and not self.log.truth:
            msg = f"{self.log.name}: tracker truth needs a simulator recording (/sim/truth)"
            raise ReplayError(msg)
        self.name, self.spec = name, spec
        recorded = meta_trk.get("deadline_s") if isinstance(meta_trk, dict) else None
        self.deadline_s = float(job.deadline_s or _deadline(recorded))
        self.progress = progress
        self.perf = perf  # times the tracker updates (injected by the tests)
        self.read_ahead = read_ahead
        self.rows: list[tuple[Any, ...]] = []
        self.failures: list[tuple[int, str]] = []
        self.notes = list(self.log.notes)
        self._truth_now: Box | None = None
        self.frame_size: tuple[float, float] | None = None  # (w, h) of the decoded frames
        self.pace = job.pace
        if job.pace == "recorded" and self.log.segments and not self.log.tracks:
            self.pace = "every"
            self.notes.append("no live track records: --pace recorded replayed every frame")

    # -- the loop -----------------------------------------------------------------------
    def run(self) -> RunResult:
        t0 = time.perf_counter()
        pending = sorted(self.log.segments, key=lambda s: s.start_seq)
        cur: _SegmentRun | None = None
        done = 0
        for af in frames_ahead(self.log, self._wanted, depth=self.read_ahead, notes=self.notes):
            fr = af.frame
            seg = None
            while pending and pending[0].start_seq <= fr.seq:
                seg = pending.pop(0)  # a later segment starting by now supersedes
            if seg is not None:
                if seg.start_seq != fr.seq:  # its init frame is not in the file (dropped)
                    self.notes.append(
                        f"segment {seg.index}: init frame {seg.start_seq} "
                        f"missing, started on frame {fr.seq}"
                    )
                cur = _SegmentRun(seg, self.spec, self.name == seg.tracker)
                self._init(cur, fr, _image(af), seg.roi)
            elif cur is not None and cur.seg.contains(fr.seq, fr.stamp_ns):
                self._frame(cur, af)
            done += 1
            if self.progress is not None and done % 50 == 0:
                self.progress(50)
        if self.progress is not None and done % 50:
            self.progress(done % 50)
        cols = self._columns()
        row = self._summary(cols, time.perf_counter() - t0)
        return RunResult(row, self._frame_table(cols))

    def _init(self, run: _SegmentRun, fr: R.FrameRecord, img: np.ndarray | None, box: Box) -> bool:
        """Start the tracker on ``box``: the segment's ROI (the lock, with its deviation
        reference as live) or a VOT re-initialisation's reference box."""
        from lockctl.core.failure import FailureConfig

        if img is None:
            return self._init_failed(run, fr, "no decodable frame to initialise on")
        h, w = img.shape[:2]
        self.frame_size = (float(w), float(h))
        seg = run.seg
        opts: dict[str, Any] = {
            "work_size": seg.working_size,
            "params": self._params(run),
            "seed": seg.seed,
            "truth": lambda: self._truth_now,
            "deadline_s": self.deadline_s,
        }
        try:
            if box is seg.roi:  # the lock (not a VOT re-init): the reference, as live
                # the ROI recorded is the box the recorded tracker started on (after any
                # MOSSE probe): it starts there as it is; another tracker is probed on it as
                # live would have (lockctl.core.tracking.probe_box).  The recorded tracker's
                # reference is the recorded one (older files: the ROI)
                started = start_lock(
                    run.name,
                    img,
                    box,
                    probe_size=not run.recorded,
                    own_reference=not run.recorded,
                    **opts,
                )
                run.tracker, box = started.run, started.box
                run.ref = (seg.ref_box or seg.roi) if run.recorded else started.reference
            elif run.name in FIRST_UPDATE_PROBE:
                # a re-init on the true box: probed as a lock would be, else MOSSE fails its
                # first update for some box sizes, a stop no tracker loss caused (issue 24)
                started = start_lock(run.name, img, box, probe_size=True, **opts)
                run.tracker, box = started.run, started.box
            else:
                run.tracker = TrackerRun.start(run.name, img, box, **opts)
        except LockctlError as exc:
            return self._init_failed(run, fr, str(exc))
        except cv2.error as exc:
            return self._init_failed(run, fr, f"OpenCV: {exc.err}")
        cfg = self.log.failure_config
        if cfg is not None:
            cfg = {k: v for k, v in cfg.items() if k in FailureConfig.__dataclass_fields__}
        if run.judge is None:
            run.judge = FailureJudge(w, h, self.job.criterion, cfg, tracker=run.name)
        # the detector's scale and jump tests start from the box the tracker starts on (the
        # operator's box, or the reference box of a re-initialisation); the position error
        # is measured from the lock's deviation reference, as reported and as the bench does
        run.judge.reset(box, run.ref)
        run.box, run.stopped, run.wait = box, False, -1
        run.newest = NewestFrame(fr.stamp_ns)  # the init costs no tracker time
        return True

    def _params(self, run: _SegmentRun) -> dict[str, Any] | None:
        """The parameters given (``--tracker-param``), else the recorded parameters that
        differ from OpenCV's defaults (the recorded tracker only).  Defaults are left out:
        some legacy trackers (MIL) cannot ``read`` params."""
        if self.job.params:
            return dict(self.job.params)
        if not run.recorded or not run.seg.params:
            return None
        from lockctl.trackers.factory import default_params

        defaults = default_params(run.name)
        changed = {k: v for k, v in run.seg.params.items() if defaults.get(k) != v}
        return changed or None

    def _init_failed(self, run: _SegmentRun, fr: R.FrameRecord, why: str) -> bool:
        run.tracker, run.stopped = None, True
        self.failures.append((fr.seq, "init"))
        self.notes.append(f"segment {run.seg.index}: {run.name} could not start: {why}")
        return False

    def _wanted(self, seq: int) -> bool:
        """Whether the tracker will likely need this frame (the reader decodes it ahead)."""
        log = self.log
        if self.pace == "recorded":
            return seq in log.tracks or any(s.start_seq == seq for s in log.segments)
        return any(
            s.start_seq <= seq and (s.end_seq is None or seq < s.end_seq) for s in log.segments
        )

    def _frame(self, run: _SegmentRun, af: AheadFrame) -> None:
        fr, next_stamp = af.frame, af.next_stamp
        seq = fr.seq
        live = self.log.tracks.get(seq)
        truth = _truth_box(self.log.truth.get(seq))
        self._truth_now = truth
        reinit = processed = False
        tracker_ok = ok = False
        failure = ""
        update_ms = math.nan
        box = run.box
        if run.wait > 0:
            run.wait -= 1
        elif run.wait == 0:  # VOT: start again on the reference box, when there is one
            ref = truth or (Box(*live.raw_box) if live is not None and live.ok else None)
            if ref is not None:
                if self._init(run, fr, _image(af), ref):
                    reinit, box = True, run.box  # the box it started on (probed)
                else:
                    run.wait = -1  # it could not start again: this segment is over
        elif run.tracker is not None and not run.stopped and self._due(run, fr, next_stamp):
            processed = True
            img = _image(af)
            if img is None:
                tracker_ok, failure = False, "degenerate"
                self.notes.append(f"frame {seq} did not decode")
            else:
                st = run.tracker.update(img, perf=self.perf)
                update_ms = st.update_ns / 1e6
                run.newest.took(fr.stamp_ns, st.update_ns)
                box, tracker_ok = st.box, st.tracker_ok
                # a plugin's own fault (exception, malformed box) is this frame's failure
                failure = st.failure
                if failure:
                    self.notes.append(f"frame {seq}: {self.name} {failure}: {st.error}")
            assert run.judge is not None and box is not None
            step = judge_step(run.judge, fr.stamp_ns, tracker_ok, box, truth, own_failure=failure)
            failure = step.reason
            ok = failure == ""
            if not ok:
                self.failures.append((seq, failure))
                if self.job.criterion.reinit:
                    run.wait = max(self.job.criterion.reinit_skip - 1, 0)
                    run.tracker = None
                else:
                    run.stopped = True
            run.box = box
        # a box to show: processed, re-initialised, or held while tracking goes on
        held = not processed and not reinit and (run.stopped or run.wait >= 0 or box is None)
        counted = processed or (self.pace == "realtime" and not held and not reinit)
        self.rows.append(
            (
                run.seg.index,
                seq,
                fr.stamp_ns,
                processed,
                counted,
                reinit,
                tracker_ok,
                ok,
                failure,
                *(NAN4 if held or box is None else box),
                *run.ref,
                *(live.raw_box if live is not None else NAN4),
                bool(live.ok) if live is not None else False,
                *(truth if truth is not None else NAN4),
                self.log.yaw_error(seq, fr.stamp_ns, run.seg.ref_yaw),
                update_ms,
            )
        )

    def _due(self, run: _SegmentRun, fr: R.FrameRecord, next_stamp: int | None) -> bool:
        if self.pace == "every":
            return True
        if self.pace == "recorded":
            return fr.seq in self.log.tracks
        # realtime: the newest-frame rule at the recorded stamps and the measured updates
        return run.newest.takes(next_stamp)

    # -- results ------------------------------------------------------------------------
    def _ident(self) -> dict[str, Any]:
        log = self.log
        return {
            "recording": log.name,
            "acquisition": log.acquisition,
            "experiment": log.acq_fields["experiment"],
            "recorded_tracker": log.recorded_tracker,
            "tracker": self.name,
            "pace": self.job.pace,
        }

    def _columns(self) -> dict[str, np.ndarray]:
        return columns(self.rows)

    def _frame_table(self, cols: dict[str, np.ndarray] | None = None) -> pd.DataFrame:
        return frame_table(self._ident(), self._columns() if cols is None else cols)

    def _summary(self, cols: dict[str, np.ndarray], wall_s: float) -> dict[str, Any]:
        return summary_row(
            self.log,
            self._ident(),
            cols,
            failures=self.failures,
            notes=self.notes,
            reinit=self.job.criterion.reinit,
            wall_s=wall_s,
            bound=self.frame_size,
        )


def run_job(
    job: Job,
    progress: Callable[[int], None] | None = None,
    *,
    perf: Callable[[], int] = time.perf_counter_ns,
    read_ahead: int = READ_AHEAD,
) -> RunResult:
    """Run one job (what the process pool and the Dask workers call)."""
    return Runner(job, progress, perf=perf, read_ahead=read_ahead).run()
