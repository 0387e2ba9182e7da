"""The bench's closed loop processes the frames the newest-frame rule picks."""

from __future__ import annotations

from pathlib import Path

import pytest

from lockctl.core.newest_frame import schedule
from lockctl.sim.config import SimConfig
from replay.bench.closed_loop import RunSpec, run_closed_loop


@pytest.mark.parametrize("cost_ms", [49.0, 65.5])  # charged 50 and 66.5 ms a frame
def test_processed_frames_are_the_rules(tmp_path: Path, cost_ms: float) -> None:
    spec = RunSpec(
        tracker="truth",
        object="s",
        disturbance="no",
        seed=0,
        duration_s=1.5,
        out_dir=str(tmp_path),
        cost_ms=cost_ms,
    )
    out = run_closed_loop(spec)
    period = SimConfig().frame_period_ns
    n = round(spec.duration_s * SimConfig().fps)
    lock_k = round(spec.lock_s * SimConfig().fps)
    # the frames after the lock, and the end of the run after them (never processed)
    stamps = [k * period for k in range(lock_k + 1, n + 1)]
    cost = round((spec.cost_ms + spec.overhead_ms) * 1e6)
    want = [lock_k + 1 + t.frame for t in schedule(stamps, [cost] * n, lock_k * period)]
    want = [k for k in want if k < n]
    got = out.frames.loc[out.frames["processed"], "frame_seq"].tolist()
    assert got == want
    assert 0 < len(got) < n - lock_k - 1  # some frames were skipped
