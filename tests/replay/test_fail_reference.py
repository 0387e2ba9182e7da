"""Replay and the closed-loop bench judge the ``error`` FAIL rule against the same
reference as the position_error_px they report: the lock's deviation reference
(LockCore.track_ref: MOSSE's own window for the ROI), not the operator's ROI.

The case is put right at the bound: MOSSE snaps its window, so on a calm run its error
from the reference is ~0 px while its error from the ROI is ~1.5 px; a bound between the
two is where judging against the ROI (as replay did) and against the reference (as the
bench does) disagree.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from replay.bench.closed_loop import RunSpec, run_closed_loop
from replay.criterion import FailCriterion
from replay.runner import Job, run_job
from replay.source import load_session

WIDTH, HEIGHT = 640, 480


def spec(out: Path, criterion: FailCriterion) -> RunSpec:
    return RunSpec(
        tracker="mosse",
        object="s",
        disturbance="no",
        seed=1,
        duration_s=3.0,
        out_dir=str(out),
        cost_ms=1.0,
        criterion=criterion,
    )


def test_replay_and_bench_agree_at_the_bound(tmp_path: Path) -> None:
    for d in ("a", "b"):
        (tmp_path / d).mkdir()
    calm = run_closed_loop(spec(tmp_path / "a", FailCriterion()))
    roi = load_session(spec(tmp_path / "a", FailCriterion()).path).segments[0].roi
    proc = calm.frames[calm.frames["processed"]]
    err_ref = float(np.median(proc["position_error_px"]))
    err_roi = float(
        np.median(
            np.hypot(roi.cx - (proc["x"] + proc["w"] / 2), roi.cy - (proc["y"] + proc["h"] / 2))
        )
    )
    assert err_roi - err_ref > 0.5, (err_ref, err_roi)  # the two references differ here
    bound_px = (err_ref + err_roi) / 2
    near = FailCriterion(error_bound=bound_px / math.hypot(WIDTH, HEIGHT), hold_s=0.3)
    bench = run_closed_loop(spec(tmp_path / "b", near)).row
    replay = run_job(
        Job(str(spec(tmp_path / "b", near).path), "recorded", "recorded", criterion=near)
    ).row
    # the criterion's judgement (replay.criterion), not the verdict: in the bench the error
    # rule does not stop the vehicle, and the truth verdict does not count it
    verdict = ("criterion_fail", "criterion_fail_reason", "criterion_failed_frame")
    assert {k: replay[k] for k in verdict} == {k: bench[k] for k in verdict}, (replay, bench)
    assert math.isclose(
        replay["median_position_error_px"], bench["median_position_error_px"], abs_tol=1e-9
    )
