"""One results model: a closed-loop bench run and the replay of its recording (the
recorded tracker at the recorded pace, which gives the live boxes bit for bit) go through
their own builders (replay/bench/rows.py, replay/run_table.py) into the same
``RunSummary`` columns, and come out equal, a stopped lock included."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from replay.bench.closed_loop import REFERENCE_COSTS_MS, RunSpec, run_closed_loop
from replay.report.tables import SUMMARY_COLUMNS
from replay.runner import Job, run_job

#: columns that say how the run was made, not what it measured
HOW = {"pace", "fidelity", "fidelity_frames", "note"}
#: the yaw error: the bench takes the attitude as sent, replay as read back (float64 both)
CLOSE = {"median_yaw_error_rad"}


def _equal(a: object, b: object) -> bool:
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    return a == b


@pytest.mark.parametrize(
    ("tracker", "disturbance", "stops"),
    [("kcf", "with", False), ("tld", "no", True)],
)
def test_bench_and_replay_rows_are_equal(
    tmp_path: Path, tracker: str, disturbance: str, stops: bool
) -> None:
    spec = RunSpec(
        tracker,
        "s",
        disturbance,
        0,
        str(tmp_path),
        duration_s=2.0,
        cost_ms=REFERENCE_COSTS_MS[tracker],
        mode="MANUAL",
    )
    bench = run_closed_loop(spec).row
    replayed = run_job(Job(str(spec.path), "recorded", "recorded")).row
    assert replayed["fidelity"] == 100.0  # the same boxes: the premise of the comparison
    assert bench["fail"] is stops  # TLD's box collapses within the first second (issue 24)
    for col in SUMMARY_COLUMNS:
        if col in HOW:
            continue
        if col in CLOSE:
            assert bench[col] == pytest.approx(replayed[col], abs=1e-12), col
        else:
            assert _equal(bench[col], replayed[col]), (col, bench[col], replayed[col])
