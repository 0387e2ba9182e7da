"""One closed-loop benchmark run: a tracker locks the simulated vehicle in virtual time.

``run_closed_loop(spec)`` drives :class:`lockctl.sim.lockstep.Lockstep` (World + ArduSub,
no sockets) with :class:`lockctl.core.lock_core.LockCore` (tracker, failure check, deviation, PI
control), frame by frame, and records everything with
:class:`recorder.writer.SessionWriter` to ``DIR/<acquisition name>.mcap``.

Timeline (virtual time, integer ns; nothing happens between events):

- frame k is captured at ``k / fps``: rendered, JPEG-encoded (q90) and recorded, with the
  attitude and the ground truth of that instant.  The tracker sees the decode of those
  bytes (the one rule), so ``rovlock replay`` reproduces the boxes;
- at ``lock_s`` the operator's box is the true target box; the lock starts there;
- a tracker that is free takes the newest captured frame it has not processed (the
  newest-frame rule, ``lockctl.core.newest_frame``, as replay's ``--pace realtime``); its
  update is *charged* ``cost_ms`` of virtual time (see ``COST MODEL``): the command it
  yields reaches the autopilot only then, and frames that arrive meanwhile are recorded
  but not processed (a frame captured at the very instant the tracker is free counts as
  arrived).  So at 30 fps a tracker charged 60 ms processes about every other frame, as
  it would live, and steers with that latency; the run ends at ``duration_s``, and a
  frame the tracker would start on only then is not processed;
- MANUAL_CONTROL is sent at every frame (the engine streams it continuously), the
  newest command, neutral before the lock and after a loss.

COST MODEL: a fixed cost per tracker update, ``cost_ms`` (the per-tracker median
update time at 640x480 on these 2-core machines, or a calibration measured on this
machine with ``rovlock bench --costs measure``; both saved in the output), plus
``OVERHEAD_MS`` for the deviation, control and command (measured well under 0.1 ms;
1 ms is charged to stay on the safe side).  A fixed cost, not the measured time of
each update, so the same seeds give the same table on any machine.  The recording says
so too: ``/lock/track``'s ``update_ns`` is the charged ``cost_ms`` (the tracker's clock
is ``charged_perf``), so the same seeds and costs give the same recording, byte for
byte, on any machine, engine and ``--jobs``; the measured time is in wall.json.

The run is judged like a replay (``replay.criterion.FailureJudge``, the default
criterion) on the frames the tracker processed, and beside that by what only the
simulator knows: the vehicle's true displacement from where it was at the lock (m)
and its true yaw error (rad), over every frame after the lock.
"""

from __future__ import annotations

import itertools
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
import pandas as pd

from lockctl.core.control import NEUTRAL, Gains
from lockctl.core.failure import FailureConfig
from lockctl.core.lock_core import CoreFrame, LockCore, StepOutput
from lockctl.core.lock_state import LockState
from lockctl.core.newest_frame import NewestFrame
from lockctl.geometry import Box
from lockctl.sim.config import SimConfig
from recorder.errors import RecorderError
from recorder.naming import AcquisitionName
from recorder.records import FrameRecord, ImuRecord, TrackRecord
from replay.bench.closed_loop_record import BENCH_EPOCH_NS, Recorder, VirtualClock, open_recorder
from replay.bench.rows import frame_row, frame_table, run_summary
from replay.criterion import FailCriterion, FailureJudge, judge_step
from replay.errors import ReplayError

#: median update ms per tracker at 640x480, ~120 px target (docs/bench.md, measured here)
REFERENCE_COSTS_MS: dict[str, float] = {
    "boosting": 60.0,
    "mil": 33.0,
    "medianflow": 1.3,
    "mosse": 0.6,
    "tld": 8.0,
    "kcf": 3.8,
    "csrt": 36.0,
    "truth": 0.0,
}
OVERHEAD_MS = 1.0


@dataclass(frozen=True)
class RunSpec:
    """One combination; picklable (a worker process gets it as it is)."""

    tracker: str
    object: str
    disturbance: str
    seed: int
    out_dir: str
    duration_s: float = 60.0
    repeat: int = 1
    cost_ms: float = 0.0
    overhead_ms: float = OVERHEAD_MS
    lock_s: float = 0.5
    mode: str = "ALT_HOLD"
    gains: dict[str, dict[str, float]] | None = None
    criterion: FailCriterion = field(default_factory=FailCriterion)
    severity: float = 1.0  # of the bubble, pole and push disturbances (SimConfig.severity)
    #: a plugin's spec when ``tracker`` (its name) alone does not find it (module:attribute)
    tracker_spec: str = ""
    #: the lost-track policy (lockctl.core.lost_policy): stop, coast or trust
    policy: str = "stop"

    @property
    def name(self) -> AcquisitionName:
        return AcquisitionName(self.disturbance, self.object, self.tracker, self.repeat)

    @property
    def path(self) -> Path:
        return Path(self.out_dir) / self.name.filename


class RunOutcome(NamedTuple):
    row: dict[str, Any]  # the deterministic summary row
    frames: pd.DataFrame  # per-frame results (replay.report.results layout)
    wall: dict[str, Any]  # wall-clock figures of this run (not deterministic)


def run_closed_loop(spec: RunSpec) -> RunOutcome:
    """Run one combination and record it; see the module doc."""
    import cv2

    threads = cv2.getNumThreads()
    cv2.setNumThreads(1)  # results must not depend on --jobs (and 2 jobs share 2 cores)
    try:
        return _ClosedLoopRun(spec).run()
    finally:
        cv2.setNumThreads(threads)


class _Item(NamedTuple):
    """A captured frame the tracker takes (its update starts when the tracker is free)."""

    seq: int
    t_ns: int  # virtual time of its capture
    stamp: int  # its stamp (BENCH_EPOCH_NS + t_ns)
    data: bytes  # the JPEG recorded; the tracker gets its decode
    att: ImuRecord
    truth: Any  # lockctl.sim Truth of that instant
    row: dict[str, Any]  # its per-frame row (replay/bench/rows.py), filled in when processed


def charged_perf(cost_ns: int) -> Callable[[], int]:
    """The clock LockCore times the tracker's update with in the bench: every read
    advances by the charged cost, and an update is timed by two reads
    (``lockctl.core.tracking.TrackerRun.update``), so each one took exactly ``cost_ns``."""
    return itertools.count(cost_ns, cost_ns).__next__


class _ClosedLoopRun:
    """One run: the simulator, the lock, the tracker's schedule and the recording."""

    def __init__(self, spec: RunSpec) -> None:
        from lockctl.core.control import DEFAULT_GAINS
        from lockctl.sim.lockstep import Lockstep

        self.spec = spec
        if spec.path.exists():
            msg = f"{spec.path} exists already; it is never overwritten (choose another --out)"
            raise ReplayError(msg)
        cfg = SimConfig(
            object=spec.object, disturbance=spec.disturbance, seed=spec.seed, severity=spec.severity
        )
        self.cfg = cfg
        self.sim = Lockstep(cfg)
        self.sim.set_mode(spec.mode)
        self.sim.arm()
        self.gains = Gains.from_dict(spec.gains) if spec.gains else DEFAULT_GAINS
        self.core = LockCore(
            tracker=spec.tracker_spec or spec.tracker,
            gains=self.gains,
            seed=spec.seed,
            failure=FailureConfig(),
            truth=lambda: self.sim.truth().box,
            perf=charged_perf(round(spec.cost_ms * 1e6)),
            policy=spec.policy,
        )
        self.period = cfg.frame_period_ns
        self.n_frames = max(1, round(spec.duration_s * cfg.fps))
        self.lock_k = min(round(spec.lock_s * cfg.fps), self.n_frames - 1)
        self.cost_ns = round((spec.cost_ms + spec.overhead_ms) * 1e6)
        self.clock = VirtualClock()
        self.judge = FailureJudge(
            cfg.width,
            cfg.height,
            spec.criterion,
            FailureConfig().to_dict(),
            tracker=spec.tracker,
        )
        self.rows: list[dict[str, Any]] = []
        self.update_ms: list[float] = []  # wall-clock, reported apart (not deterministic)
        self.rec: Recorder | None = None  # opened at the lock
        self.newest = NewestFrame(0)  # the tracker's schedule, virtual time
        self.pending: StepOutput | None = None  # the update under way; lands at busy_until
        self.waiting: _Item | None = None  # taken while busy: started when the tracker is free
        self.cmd = NEUTRAL  # the newest command, sent at every frame
        self.fail: tuple[int, str] | None = None  # the first failed frame and its reason
        self.stop: tuple[int, str] | None = None  # the frame LockCore stopped on, and why
        self.paused: int | None = None  # the frame a coast lock first paused on
        self.lock_pose: tuple[float, float, float, float] | None = None

    def run(self) -> RunOutcome:
        wall0 = time.perf_counter()
        stopped = False
        try:
            for k in range(self.n_frames):
                self._frame(k)
            if self.rec is not None:
                self._advance_to(self.n_frames * self.period)
                if self.pending is not None:
                    self._complete()
                end = self.core.unlock(BENCH_EPOCH_NS + self.sim.time_ns, reason="end of run")
                self.rec.put_all(end.records)
        except KeyboardInterrupt:  # Ctrl-C, SIGTERM, SIGHUP (lockctl.cli.main.Stopped)
            stopped = True
            raise
        finally:
            self.sim.manual_control(*NEUTRAL)  # every exit path: neutral first, then the file
            self._finish_recording()
            if stopped:
                self._keep_as_part()
        frames = frame_table(self.spec, self.rows)
        row = run_summary(
            self.spec,
            frames,
            self.fail,
            self.lock_k,
            self.n_frames,
            self.cfg.fps,
            self.core.ref_box,
            (float(self.cfg.width), float(self.cfg.height)),
            self.stop,
            self.paused,
        ).row()
        return RunOutcome(row, frames, self._wall(time.perf_counter() - wall0))

    # -- the timeline ----------------------------------------------------------------------
    def _frame(self, k: int) -> None:
        """Frame ``k``: the updates that end by its capture, then its capture and offer."""
        t_ns = k * self.period
        if self.rec is not None:
            self._advance_to(t_ns)
        else:
            self._tick(t_ns)
        if k < self.lock_k:  # before the lock: nothing is recorded (render changes no state)
            self.sim.manual_control(*NEUTRAL)
            return
        item = self._capture(k, t_ns)
        if k != self.lock_k:
            self._offer(item)
        self.sim.manual_control(*self.cmd)

    def _tick(self, t_ns: int) -> None:
        self.sim.advance(t_ns - self.sim.time_ns)
        self.clock.now_ns = self.sim.time_ns

    def _advance_to(self, t_ns: int) -> None:
        """Up to ``t_ns``: each update that ends by then lands (its command to the autopilot),
        and the frame taken meanwhile starts at once."""
        while self.pending is not None and self.newest.busy_until <= t_ns:
            self._tick(self.newest.busy_until)
            self._complete()
            if self.waiting is not None:
                self._start(self.waiting)
        self._tick(t_ns)

    def _offer(self, item: _Item) -> None:
        """The newest-frame rule: the frame is taken unless the next one (or the end of the
        run) comes by the time the tracker is free; taken, it starts now or when free."""
        if not self.newest.takes((item.seq + 1) * self.period):
            return  # skipped: recorded, not processed
        assert self.waiting is None, "the rule takes at most one frame while busy"
        if self.pending is None:
            self._start(item)
        else:
            self.waiting = item

    def _capture(self, k: int, t_ns: int) -> _Item:
        """Render, encode and record frame ``k`` with its attitude and truth; at the lock
        frame, lock on the true box and open the recording."""
        from lockctl.video.frames import encode_jpeg

        data = encode_jpeg(self.sim.render())
        att = self.sim.attitude()
        att = att._replace(stamp_ns=BENCH_EPOCH_NS + att.stamp_ns)
        truth = self.sim.truth()
        st = BENCH_EPOCH_NS + self.sim.time_ns
        lock_out = self._lock(k, st, data, att, truth) if k == self.lock_k else None
        rec = self.rec
        assert rec is not None and self.lock_pose is not None
        rec.put(FrameRecord(k, st, "jpeg", data, self.cfg.width, self.cfg.height))
        rec.put(att)
        rec.put(truth.record(k)._replace(stamp_ns=st))
        row = frame_row(self.spec, k, st, truth, self.lock_pose, att.yaw, self.core)
        self.rows.append(row)
        if lock_out is not None:
            rec.put_all(lock_out.records)
        return _Item(k, t_ns, st, data, att, truth, row)

    def _lock(self, k: int, st: int, data: bytes, att: ImuRecord, truth: Any) -> StepOutput:
        from lockctl.video.frames import decode_jpeg

        if truth.box is None or not truth.visible:
            msg = f"{self.spec.name.filename}: the target is not in view at the lock"
            raise ReplayError(msg)
        out = self.core.lock(CoreFrame(k, st, decode_jpeg(data)), truth.box, att, st)
        assert self.core.ref_box is not None
        # the position error is what the controller sees: against the deviation
        # reference (the tracker's own box for fixed-window trackers, LockCore)
        self.judge.reset(self.core.ref_box, self.core.track_ref or self.core.ref_box)
        self.lock_pose = (truth.x, truth.y, truth.z, truth.yaw)
        self.newest = NewestFrame(self.sim.time_ns)  # the lock costs no tracker time
        self.rec = open_recorder(self.spec, self.core, self.cfg, self.gains, self.clock)
        return out

    # -- the tracker -----------------------------------------------------------------------
    def _start(self, item: _Item) -> None:
        """The tracker takes ``item`` now; its command lands cost_ns later."""
        from lockctl.video.frames import decode_jpeg

        self.waiting = None
        if self.core.state != LockState.LOCKED:
            return  # lost: no tracker work, not processed
        frame = CoreFrame(item.seq, item.stamp, decode_jpeg(item.data))
        t0 = time.perf_counter_ns()
        out = self.core.step(frame, item.att, BENCH_EPOCH_NS + self.sim.time_ns)
        self.update_ms.append((time.perf_counter_ns() - t0) / 1e6)
        track = next((r for r in out.records if isinstance(r, TrackRecord)), None)
        item.row["processed"] = track is not None
        if track is not None:
            self._judge(item, track)
        if out.failure and self.stop is None:
            self.stop = (item.seq, out.failure)
        if self.paused is None and any(e.kind == "track_coast" for e in out.events):
            self.paused = item.seq
        self.pending = out
        begin = self.newest.took(item.t_ns, self.cost_ns)
        assert begin == self.sim.time_ns, "an update starts when its frame and the tracker are"

    def _judge(self, item: _Item, track: TrackRecord) -> None:
        """The frame's row, and the replay criterion on it until the first failure."""
        from lockctl.trackers.protocol import PLUGIN_REASONS

        row, raw, tb = item.row, Box(*track.raw_box), item.truth.box
        # a plugin's own fault (exception, malformed) is the reason, as live; the truth
        # test counts only while the target is visible (criterion.py)
        own = track.failure if track.failure in PLUGIN_REASONS else ""
        visible = tb is not None and bool(item.truth.visible)
        step = judge_step(
            self.judge,
            item.stamp,
            bool(track.tracker_ok),
            raw,
            tb,
            truth_visible=visible,
            own_failure=own,
        )
        row.update(dict(zip(("x", "y", "w", "h"), raw, strict=True)))
        row["tracker_ok"] = bool(track.tracker_ok)
        row["position_error_px"] = step.position_error
        row["iou_truth"] = step.iou_truth
        row["centre_error_truth_px"] = step.centre_error_truth
        if self.fail is None and step.reason:
            self.fail = (item.seq, step.reason)
            row["failure"] = step.reason

    def _complete(self) -> None:
        """The pending update lands: its records, and its command to the autopilot."""
        out, self.pending = self.pending, None
        assert out is not None and self.rec is not None
        self.rec.put_all(out.records)
        self.cmd = out.command
        self.sim.manual_control(*self.cmd)

    # -- the end ---------------------------------------------------------------------------
    def _finish_recording(self) -> None:

        if self.rec is None:
            return
        try:
            self.rec.writer.finish(timeout=120)
        except RecorderError as exc:
            raise ReplayError(str(exc)) from None

    def _keep_as_part(self) -> None:
        """A run stopped before its end is not a bench recording: its file (readable, but
        short) goes back to ``NAME.mcap.part``, as a file that was never published, so no
        report or rerun takes it for a finished run (docs/bench.md, "Stopping a bench")."""
        from recorder.files import part_path_for

        final = self.rec.writer.on_disk if self.rec is not None else None
        if final is None or final.suffix == ".part":
            return
        part = part_path_for(final)
        try:
            if not part.exists():
                final.rename(part)
        except OSError:
            pass  # the file stays as it is; the stop goes on

    def _wall(self, wall_s: float) -> dict[str, Any]:
        """The wall-clock figures of this run (not deterministic: kept out of the row)."""
        upd = np.asarray(self.update_ms, float)
        writer = self.rec.writer if self.rec is not None else None
        return {
            "recording": self.spec.name.filename,
            "tracker": self.spec.tracker,
            "wall_s": round(wall_s, 3),
            "update_ms_median": round(float(np.median(upd)), 3) if upd.size else None,
            "update_ms_mean": round(float(upd.mean()), 3) if upd.size else None,
            "real_fps": round(1000.0 / float(np.median(upd)), 1)
            if upd.size and upd.any()
            else None,
            "virtual_s_per_wall_s": round(self.spec.duration_s / wall_s, 2) if wall_s > 0 else None,
            "writer": {
                "records": writer.stats.records,
                "bytes": writer.stats.bytes,
                "drops": writer.stats.drops,
            }
            if writer is not None
            else None,
        }
