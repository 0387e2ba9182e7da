"""One closed-loop benchmark run: a tracker locks the simulated vehicle in virtual time.

``run_closed_loop(spec)`` drives :class:`lockctl.sim.lockstep.Lockstep` (World + ArduSub,
no sockets) with :class:`lockctl.session.LockCore` (tracker, failure check, deviation, PI
control), frame by frame, and records everything with
:class:`recorder.writer.SessionWriter` to ``DIR/<acquisition name>.mcap``.

Timeline (virtual time, integer ns; nothing happens between events):

- frame k is captured at ``k / fps``: rendered, JPEG-encoded (q90) and recorded, with the
  attitude and the ground truth of that instant.  The tracker sees the decode of those
  bytes (the one rule), so ``rovlock replay`` reproduces the boxes;
- at ``lock_s`` the operator's box is the true target box; the lock starts there;
- a tracker that is free takes the newest captured frame it has not processed; its
  update is *charged* ``cost_ms`` of virtual time (see ``COST MODEL``): the command it
  yields reaches the autopilot only then, and frames that arrive meanwhile are recorded
  but not processed.  So at 30 fps a tracker charged 60 ms processes about every other
  frame, as it would live, and steers with that latency;
- MANUAL_CONTROL is sent at every frame (the engine streams it continuously), the
  newest command, neutral before the lock and after a loss.

COST MODEL: a fixed cost per tracker update, ``cost_ms`` (the per-tracker median
update time at 640x480 on these 2-core machines, or a calibration measured on this
machine with ``rovlock bench --costs measure``; both saved in the output), plus
``OVERHEAD_MS`` for the deviation, control and command (measured well under 0.1 ms;
1 ms is charged to stay on the safe side).  A fixed cost, not the measured time of
each update, so the same seeds give the same table on any machine.

The run is judged like a replay (``replay.criterion.FailureJudge``, the default
criterion) on the frames the tracker processed, and beside that by what only the
simulator knows: the vehicle's true displacement from where it was at the lock (m)
and its true yaw error (rad), over every frame after the lock.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
import pandas as pd

from lockctl.control import NEUTRAL, Controller, Gains
from lockctl.failure import FailureConfig
from lockctl.geometry import Box
from lockctl.lock_state import LockState
from lockctl.metadata import (
    SafetyTimings,
    SessionInfo,
    VehicleInfo,
    VideoInfo,
    config_text,
    session_metadata,
)
from lockctl.session import MAX_DT_S, CoreFrame, LockCore
from lockctl.sim.config import SimConfig
from recorder.naming import AcquisitionName
from recorder.records import FrameRecord, Record, TrackRecord
from replay.bench_rows import frame_row, frame_table, summary_row
from replay.criterion import FailCriterion, FailureJudge
from replay.errors import ReplayError

#: virtual time 0 is stamped as 2026-01-01T00:00:00Z, so recordings are deterministic
BENCH_EPOCH_NS = 1_767_225_600 * 10**9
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
_RETRY_S = 30.0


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

    @property
    def name(self) -> AcquisitionName:
        return AcquisitionName(self.disturbance, self.object, self.tracker, self.repeat)

    @property
    def path(self) -> Path:
        return Path(self.out_dir) / self.name.filename


class RunOutcome(NamedTuple):
    row: dict[str, Any]  # the deterministic summary row
    frames: pd.DataFrame  # per-frame results (replay.results layout)
    wall: dict[str, Any]  # wall-clock figures of this run (not deterministic)


class _VirtualClock:
    """The writer's clock: log_time follows virtual time."""

    def __init__(self) -> None:
        self.now_ns = 0

    def __call__(self) -> int:
        return BENCH_EPOCH_NS + self.now_ns


def _metadata(spec: RunSpec, core: LockCore, cfg: SimConfig, gains: Gains) -> dict:
    """The one session-metadata builder of lockctl.metadata, as the live engine uses it."""
    # MANUAL_CONTROL goes out at every frame; no link to lose, no stream to stall here
    timings = SafetyTimings(
        max_dt_s=MAX_DT_S,
        manual_control_hz=float(cfg.fps),
        command_ttl_s=None,
        video_stall_s=None,
        link_lost_s=None,
    )
    return session_metadata(
        SessionInfo(
            path=spec.path,
            object=spec.object,
            disturbance=spec.disturbance,
            severity=spec.severity,
            core=core,
            gains=gains,
            timings=timings,
            vehicle=VehicleInfo(
                url="sim", autopilot="ArduSub (rovlock simulator, lockstep)", mode=spec.mode
            ),
            video=VideoInfo(
                "rovlock simulator (lockstep)", "jpeg", cfg.width, cfg.height, float(cfg.fps)
            ),
            started_ns=BENCH_EPOCH_NS,
            host="lockstep",
            simulator=cfg,
            bench={
                "cost_ms": spec.cost_ms,
                "overhead_ms": spec.overhead_ms,
                "lock_s": spec.lock_s,
                "duration_s": spec.duration_s,
                "cost_model": "fixed virtual time per tracker update (replay/closedloop.py)",
            },
        )
    )


class _Recorder:
    """SessionWriter with back-pressure: the lockstep loop outruns the disk at times, and a
    benchmark must not drop records, so a full queue is waited on (bounded)."""

    def __init__(self, writer: Any) -> None:
        self.writer = writer

    def put(self, record: Record) -> None:
        if self.writer.submit(record):
            return
        deadline = time.monotonic() + _RETRY_S
        while not self.writer.submit(record):
            if self.writer.error is not None:
                raise ReplayError(str(self.writer.error))
            if time.monotonic() > deadline:
                msg = f"{self.writer.path.name}: the writer did not drain in {_RETRY_S:g} s"
                raise ReplayError(msg)
            time.sleep(0.002)

    def put_all(self, records: tuple[Record, ...]) -> None:
        for r in records:
            self.put(r)


def run_closed_loop(spec: RunSpec) -> RunOutcome:
    """Run one combination and record it; see the module doc."""
    import cv2

    threads = cv2.getNumThreads()
    cv2.setNumThreads(1)  # results must not depend on --jobs (and 2 jobs share 2 cores)
    try:
        return _run(spec)
    finally:
        cv2.setNumThreads(threads)


def _run(spec: RunSpec) -> RunOutcome:
    from lockctl.sim.lockstep import Lockstep
    from lockctl.tracker_protocol import PLUGIN_REASONS
    from lockctl.video import decode_jpeg, encode_jpeg
    from recorder.errors import RecorderError
    from recorder.writer import SessionWriter

    wall0 = time.perf_counter()
    cfg = SimConfig(
        object=spec.object, disturbance=spec.disturbance, seed=spec.seed, severity=spec.severity
    )
    sim = Lockstep(cfg)
    sim.set_mode(spec.mode)
    sim.arm()
    gains = Gains.from_dict(spec.gains) if spec.gains else None
    if gains is None:
        from lockctl.control import DEFAULT_GAINS

        gains = DEFAULT_GAINS
    ctl = Controller(gains)
    core = LockCore(
        tracker=spec.tracker_spec or spec.tracker,
        gains=gains,
        seed=spec.seed,
        controller=ctl,
        failure=FailureConfig(),
        truth=lambda: sim.truth().box,
    )
    period = cfg.frame_period_ns
    n_frames = max(1, round(spec.duration_s * cfg.fps))
    lock_k = min(round(spec.lock_s * cfg.fps), n_frames - 1)
    cost_ns = round((spec.cost_ms + spec.overhead_ms) * 1e6)
    clock = _VirtualClock()
    path = spec.path
    if path.exists():
        msg = f"{path} exists already; it is never overwritten (choose another --out)"
        raise ReplayError(msg)

    judge = FailureJudge(cfg.width, cfg.height, spec.criterion, FailureConfig().to_dict())
    rows: list[dict[str, Any]] = []
    update_ms: list[float] = []
    state: dict[str, Any] = {
        "busy_until": None,
        "pending": None,
        "newest": None,
        "cmd": NEUTRAL,
        "fail": None,
        "ref": None,
    }
    lock_pose: tuple[float, float, float, float] | None = None

    def stamp(t_ns: int) -> int:
        return BENCH_EPOCH_NS + t_ns

    def start(rec: _Recorder, item: dict[str, Any]) -> None:
        """The tracker takes ``item`` now; its command lands cost_ns later."""
        state["newest"] = None
        if core.state != LockState.LOCKED:
            item["row"]["processed"] = False
            return
        frame = CoreFrame(item["seq"], item["stamp"], decode_jpeg(item["data"]))
        t0 = time.perf_counter_ns()
        out = core.step(frame, item["att"], stamp(sim.time_ns))
        update_ms.append((time.perf_counter_ns() - t0) / 1e6)
        track = next((r for r in out.records if isinstance(r, TrackRecord)), None)
        row = item["row"]
        row["processed"] = track is not None
        if track is not None:
            raw = Box(*track.raw_box)
            err = judge.position_error(raw)
            tb = item["truth"].box
            row.update(dict(zip(("x", "y", "w", "h"), raw, strict=True)))
            row["tracker_ok"] = bool(track.tracker_ok)
            row["position_error_px"] = err
            row["iou_truth"] = tb.iou(raw) if tb is not None else math.nan
            row["centre_error_truth_px"] = (
                math.hypot(tb.cx - raw.cx, tb.cy - raw.cy) if tb is not None else math.nan
            )
            if state["fail"] is None:
                # the truth test counts only while the target is visible (criterion.py)
                visible = tb is not None and item["truth"].visible
                # a plugin's own fault (exception, malformed) is the reason, as live
                own = track.failure if track.failure in PLUGIN_REASONS else ""
                reason = own or judge.check(
                    item["stamp"],
                    bool(track.tracker_ok),
                    raw,
                    err,
                    row["iou_truth"] if visible else None,
                )
                if reason:
                    state["fail"] = (item["seq"], reason)
                    row["failure"] = reason
        state["pending"] = out
        state["busy_until"] = sim.time_ns + cost_ns

    def complete(rec: _Recorder) -> None:
        out = state["pending"]
        state["pending"] = state["busy_until"] = None
        rec.put_all(out.records)
        state["cmd"] = out.command
        sim.manual_control(*state["cmd"])

    def advance_to(rec: _Recorder, t_ns: int) -> None:
        while state["busy_until"] is not None and state["busy_until"] <= t_ns:
            sim.advance(state["busy_until"] - sim.time_ns)
            clock.now_ns = sim.time_ns
            complete(rec)
            if state["newest"] is not None:  # the newest frame captured while busy
                start(rec, state["newest"])
        sim.advance(t_ns - sim.time_ns)
        clock.now_ns = sim.time_ns

    writer = None
    rec: _Recorder | None = None
    try:
        for k in range(n_frames):
            if rec is not None:
                advance_to(rec, k * period)
            else:
                sim.advance(k * period - sim.time_ns)
                clock.now_ns = sim.time_ns
            if k < lock_k:  # before the lock: nothing is recorded (render changes no state)
                sim.manual_control(*NEUTRAL)
                continue
            data = encode_jpeg(sim.render())
            att = sim.attitude()
            att = att._replace(stamp_ns=stamp(att.stamp_ns))
            truth = sim.truth()
            st = stamp(sim.time_ns)
            if k == lock_k:
                if truth.box is None or not truth.visible:
                    msg = f"{spec.name.filename}: the target is not in view at the lock"
                    raise ReplayError(msg)
                frame = CoreFrame(k, st, decode_jpeg(data))
                out = core.lock(frame, truth.box, att, st)
                assert core.ref_box is not None
                # the position error is what the controller sees: against the deviation
                # reference (the tracker's own box for fixed-window trackers, LockCore)
                state["ref"] = core.track_ref or core.ref_box
                judge.reset(core.ref_box, state["ref"])
                lock_pose = (truth.x, truth.y, truth.z, truth.yaw)
                try:
                    writer = SessionWriter(
                        path,
                        metadata=_metadata(spec, core, cfg, gains),
                        config_text=_config_text(spec, gains),
                        clock=clock,
                    ).open()
                except RecorderError as exc:
                    raise ReplayError(str(exc)) from None
                rec = _Recorder(writer)
            assert rec is not None
            rec.put(FrameRecord(k, st, "jpeg", data, cfg.width, cfg.height))
            rec.put(att)
            rec.put(truth.record(k)._replace(stamp_ns=st))
            assert lock_pose is not None
            row = frame_row(spec, k, st, truth, lock_pose, att.yaw, core)
            rows.append(row)
            if k == lock_k:
                rec.put_all(out.records)
                row["processed"] = False
            else:
                item = {"seq": k, "stamp": st, "data": data, "att": att, "truth": truth, "row": row}
                state["newest"] = item
                if state["busy_until"] is None:
                    start(rec, item)
                else:
                    row["processed"] = False
            sim.manual_control(*state["cmd"])
        if rec is not None:
            advance_to(rec, n_frames * period)
            if state["pending"] is not None:
                complete(rec)
            rec.put_all(core.unlock(stamp(sim.time_ns), reason="end of run").records)
    finally:
        sim.manual_control(*NEUTRAL)  # every exit path: neutral first, then the recording
        if writer is not None:
            try:
                writer.finish(timeout=120)
            except RecorderError as exc:
                raise ReplayError(str(exc)) from None
    frames = frame_table(spec, rows)
    wall_s = time.perf_counter() - wall0
    row = summary_row(spec, frames, state["fail"], lock_k, n_frames, cfg.fps)
    upd = np.asarray(update_ms, float)
    wall = {
        "recording": spec.name.filename,
        "tracker": spec.tracker,
        "wall_s": round(wall_s, 3),
        "update_ms_median": round(float(np.median(upd)), 3) if upd.size else None,
        "update_ms_mean": round(float(upd.mean()), 3) if upd.size else None,
        "real_fps": round(1000.0 / float(np.median(upd)), 1) if upd.size and upd.any() else None,
        "virtual_s_per_wall_s": round(spec.duration_s / wall_s, 2) if wall_s > 0 else None,
        "writer": {
            "records": writer.stats.records,
            "bytes": writer.stats.bytes,
            "drops": writer.stats.drops,
        }
        if writer is not None
        else None,
    }
    return RunOutcome(row, frames, wall)


def _config_text(spec: RunSpec, gains: Gains) -> str:
    keys = (
        "tracker",
        "object",
        "disturbance",
        "seed",
        "duration_s",
        "cost_ms",
        "overhead_ms",
        "lock_s",
        "mode",
        "severity",
    )
    return config_text(
        "rovlock bench run (closed loop, lockstep virtual time)",
        {k: getattr(spec, k) for k in keys},
        gains,
    )
