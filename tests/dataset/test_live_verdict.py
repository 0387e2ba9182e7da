"""The dataset index judges a recorded run as the bench judged it: a closed-loop bench run
(replay.bench.closed_loop, the simulator in virtual time, recorded) indexed as a dataset
gets, in its manifest row, the verdict of its bench row (system and tracker, reasons and
frames, the stop's class by the truth), under each lost-track policy; the vehicle's true
displacement from its lock read back from the recording is the bench's, frame by frame."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from replay.bench.closed_loop import REFERENCE_COSTS_MS, RunSpec, run_closed_loop
from replay.dataset.index import index_dataset
from replay.source import load_session

#: manifest column <- bench summary column
SAME = {
    "fail": "fail",
    "fail_reason": "fail_reason",
    "first_failed_frame": "first_failed_frame",
    "verdict": "verdict",
    "tracker_fail": "tracker_fail",
    "tracker_fail_reason": "tracker_fail_reason",
    "stop_class": "stop_class",
    "criterion_fail": "criterion_fail",
}


@pytest.mark.parametrize(
    ("tracker", "disturbance", "policy", "duration_s", "reason", "lost"),
    [
        ("kcf", "with", "stop", 3.0, "", False),  # held through the push
        # stopped by the detector on a box collapsed inside the target (issue 24): the
        # vehicle is no longer held, yet the tracker had not lost the object
        ("tld", "no", "stop", 3.0, "shrink", False),
        ("tld", "no", "trust", 6.0, "out_of_view", True),  # not stopped: the vehicle lost it
        ("tld", "no", "coast", 4.0, "coast_timeout", True),  # paused, never resumed: a loss
    ],
)
def test_the_index_gives_a_bench_recording_its_bench_verdict(
    tmp_path: Path,
    tracker: str,
    disturbance: str,
    policy: str,
    duration_s: float,
    reason: str,
    lost: bool,
) -> None:
    spec = RunSpec(
        tracker,
        "s",
        disturbance,
        0,
        str(tmp_path),
        duration_s=duration_s,
        cost_ms=REFERENCE_COSTS_MS[tracker],
        mode="MANUAL",
        policy=policy,
    )
    run = run_closed_loop(spec)
    bench = run.row
    assert bench["fail_reason"] == reason, bench["fail_reason"]  # the case it is meant to be
    assert bench["lost_object"] is lost, bench
    index_dataset(tmp_path)
    rows = json.loads((tmp_path / "manifest.json").read_text())["recordings"]
    row = next(r for r in rows if r["file"] == spec.path.name)
    for manifest_col, bench_col in SAME.items():
        assert row[manifest_col] == bench[bench_col], (manifest_col, row, bench)
    assert row["verdict"] == "truth"

    # the displacement the `displaced` rule judges: the recording's truth gives the bench's
    log = load_session(spec.path)
    frames = run.frames.iloc[1:]  # after the lock frame
    seqs = frames["frame_seq"].to_numpy(np.int64)
    lock = np.full(len(seqs), log.segments[0].start_seq, np.int64)
    got = log.displacement_m(seqs, lock)
    want = frames["true_position_error_m"].to_numpy(float)
    assert np.allclose(got, want, rtol=0, atol=1e-9, equal_nan=False)
