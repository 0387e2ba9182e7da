"""The recording of one closed-loop bench run (replay/bench/closed_loop.py): its clock, its
metadata and config text (the one builder of lockctl.metadata, as live) and a writer
that never drops a record.

Virtual time 0 is stamped as ``BENCH_EPOCH_NS`` and the writer's clock follows virtual
time, so the same seeds give the same recording on any machine.
"""

from __future__ import annotations

import time
from typing import TYPE_CHECKING, Any

from lockctl.core.control import Gains
from lockctl.core.lock_core import MAX_DT_S, LockCore
from lockctl.metadata import (
    SafetyTimings,
    SessionInfo,
    VehicleInfo,
    VideoInfo,
    config_text,
    session_metadata,
)
from lockctl.sim.config import SimConfig
from recorder.errors import RecorderError
from recorder.records import Record
from replay.errors import ReplayError

if TYPE_CHECKING:
    from replay.bench.closed_loop import RunSpec

#: virtual time 0 is stamped as 2026-01-01T00:00:00Z, so recordings are deterministic
BENCH_EPOCH_NS = 1_767_225_600 * 10**9
_RETRY_S = 30.0


class VirtualClock:
    """The writer's clock: log_time follows virtual time."""

    def __init__(self) -> None:
        self.now_ns = 0

    def __call__(self) -> int:
        return BENCH_EPOCH_NS + self.now_ns


def run_metadata(spec: RunSpec, core: LockCore, cfg: SimConfig, gains: Gains) -> dict:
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
                "policy": spec.policy,
                "duration_s": spec.duration_s,
                "cost_model": "fixed virtual time per tracker update (replay/bench/closed_loop.py)",
            },
        )
    )


class Recorder:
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


def open_recorder(
    spec: RunSpec, core: LockCore, cfg: SimConfig, gains: Gains, clock: Any
) -> Recorder:
    """The run's recording, opened at the lock (the metadata records the lock's tracker)."""
    from recorder.writer import SessionWriter

    try:
        writer = SessionWriter(
            spec.path,
            metadata=run_metadata(spec, core, cfg, gains),
            config_text=run_config_text(spec, gains),
            clock=clock,
            chunk_by_log_time=True,  # virtual time: the same run is the same file
        ).open()
    except RecorderError as exc:
        raise ReplayError(str(exc)) from None
    return Recorder(writer)


def run_config_text(spec: RunSpec, gains: Gains) -> str:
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
