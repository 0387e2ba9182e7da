"""With no disturbance the water and the IMU still move the locked vehicle a little."""

from __future__ import annotations

from pathlib import Path

import pytest

from replay.bench.closed_loop import REFERENCE_COSTS_MS, RunSpec, run_closed_loop


@pytest.mark.parametrize("tracker", ["truth", "kcf"])
def test_no_disturbance_yaw_errors_are_nonzero_and_bounded(tracker: str, tmp_path: Path) -> None:
    spec = RunSpec(
        tracker=tracker,
        object="s",
        disturbance="no",
        seed=0,
        out_dir=str(tmp_path),
        duration_s=6.0,
        cost_ms=REFERENCE_COSTS_MS[tracker],
        mode="MANUAL",
    )
    out = run_closed_loop(spec)
    row, frames = out.row, out.frames
    assert not row["fail"]
    after = frames.iloc[5:]  # the frames after the lock settled
    true_yaw = after["true_yaw_error_rad"].abs()
    ctl_yaw = after["yaw_error_rad"].dropna().abs()
    assert true_yaw.max() > 1e-4 and ctl_yaw.max() > 1e-4  # the old world: exactly 0.000
    assert true_yaw.max() < 0.1 and ctl_yaw.max() < 0.1  # ~6 deg: held, not lost
    assert 0.0 < row["true_yaw_error_rad"] < 0.05
    assert 0.0 < row["median_yaw_error_rad"] < 0.05
    # what the controller sees (the IMU) is not the truth
    assert (after["yaw_error_rad"] != after["true_yaw_error_rad"]).any()
