"""The per-frame metrics and the failure criterion, on hand-made numbers."""

from __future__ import annotations

import math

import numpy as np
import pytest

from lockctl.geometry import Box
from replay import metrics as M
from replay.criterion import FailCriterion, FailureJudge

NAN4 = [math.nan] * 4


def test_iou_matches_box_iou_and_handles_missing() -> None:
    rng = np.random.default_rng(3)
    a = rng.uniform(0, 100, (50, 4))
    b = rng.uniform(0, 100, (50, 4))
    got = M.iou(a, b)
    want = [Box(*r).iou(Box(*s)) for r, s in zip(a, b, strict=True)]
    assert np.allclose(got, want)
    out = M.iou(np.array([[0, 0, 10, 10], NAN4]), np.array([[5, 0, 10, 10], [0, 0, 1, 1]]))
    assert out[0] == pytest.approx(50 / 150)
    assert math.isnan(out[1])
    assert M.iou(np.array([[0, 0, 0, 0]]), np.array([[0, 0, 0, 0]]))[0] == 0.0


def test_position_error_and_centre_error() -> None:
    assert M.position_error([3.0], [4.0])[0] == 5.0
    err = M.centre_error(np.array([[0, 0, 10, 10]]), np.array([[3, 4, 10, 10]]))
    assert err[0] == pytest.approx(5.0)


def test_success_auc_and_precision() -> None:
    assert M.success_auc(np.ones(10)) == pytest.approx(20 / 21)  # IoU 1 > every t < 1
    assert M.success_auc(np.zeros(10)) == 0.0
    assert math.isnan(M.success_auc(np.array([math.nan])))
    half = np.array([0.5] * 4 + [math.nan])
    # thresholds 0 .. 0.45 (10 of 21) are exceeded by 0.5
    assert M.success_auc(half) == pytest.approx(10 / 21)
    assert M.precision_at(np.array([1.0, 19.9, 20.0, 25.0, math.nan])) == pytest.approx(0.75)


def test_fidelity_is_exact_equality() -> None:
    live = np.array([[1.0, 2.0, 3.0, 4.0], [5.0, 6.0, 7.0, 8.0], NAN4, [1.0, 1.0, 1.0, 1.0]])
    rep = live.copy()
    rep[3, 0] = np.nextafter(1.0, 2.0)  # one ulp off is a difference
    pct, n = M.fidelity(rep, live)
    assert n == 3
    assert pct == pytest.approx(200 / 3)
    assert M.fidelity(live, live) == (100.0, 3)
    assert math.isnan(M.fidelity(np.array([NAN4]), np.array([NAN4]))[0])


def test_nan_stat() -> None:
    v = np.array([1.0, 2.0, 3.0, math.nan, math.inf])
    assert M.nan_stat(v, "median") == 2.0
    assert M.nan_stat(v, "mean") == 2.0
    assert M.nan_stat(np.arange(101.0), "p95") == pytest.approx(95.0)
    assert math.isnan(M.nan_stat(np.array([]), "median"))
    with pytest.raises(ValueError):
        M.nan_stat(v, "mode")


def test_judge_error_bound_needs_hold_time() -> None:
    crit = FailCriterion(error_bound=0.25, hold_s=1.0, use_detector=False)
    judge = FailureJudge(640, 480, crit)
    assert judge.bound_px == pytest.approx(200.0)
    box = Box(10, 10, 50, 50)
    judge.reset(box)
    s = 1_000_000_000
    assert judge.check(0, True, box, 250.0) == ""
    assert judge.check(s, True, box, 250.0) == ""  # exactly the hold time: not yet
    assert judge.check(s // 2 * 3, True, box, 10.0) == ""  # back under the bound: reset
    assert judge.check(2 * s, True, box, 250.0) == ""
    assert judge.check(3 * s + 1, True, box, 250.0) == "error"
    assert judge.check(4 * s, False, box, 1.0) == "tracker"


@pytest.mark.parametrize("use_detector", [True, False])
def test_judge_gives_the_trackers_first_flag_a_grace_as_live(use_detector: bool) -> None:
    """As LockCore under ``stop`` (lockctl.core.lost_policy.first_flag_grace): the flag on
    the first update after a (re)start is no stop; on any later update it is."""
    judge = FailureJudge(640, 480, FailCriterion(use_detector=use_detector))
    box = Box(100, 100, 80, 80)
    judge.reset(box)
    assert judge.stop_reason(False, box) == ""
    assert judge.stop_reason(True, box) == ""
    assert judge.stop_reason(False, box) == "tracker"
    judge.reset(box)  # a VOT re-init starts the count again
    assert judge.stop_reason(False, box) == ""
    assert judge.stop_reason(False, box) == "tracker"


def test_judge_truth_overlap() -> None:
    judge = FailureJudge(640, 480, FailCriterion(use_detector=False, truth_hold_s=0.5))
    box = Box(10, 10, 50, 50)
    judge.reset(box)
    assert judge.check(0, True, box, 0.0, truth_iou=0.0) == ""
    assert judge.check(400_000_000, True, box, 0.0, truth_iou=0.1) == ""
    assert judge.check(500_000_000, True, box, 0.0, truth_iou=0.0) == ""
    assert judge.check(1_000_000_001, True, box, 0.0, truth_iou=0.0) == "truth"
    assert judge.check(2_000_000_000, True, box, 0.0, truth_iou=math.nan) == ""


def test_the_oracle_is_judged_without_the_jump_test() -> None:
    """As live (lockctl.core.failure): the judge of the oracle's true boxes has no jump test."""
    ref, far = Box(270, 190, 100, 100), Box(390, 190, 100, 100)  # 120 px in one frame
    for tracker, reason in (("kcf", "jump"), ("truth", "")):
        judge = FailureJudge(640, 480, FailCriterion(), tracker=tracker)
        judge.reset(ref)
        assert judge.check(0, True, far, judge.position_error(far)) == reason


def test_criterion_round_trip() -> None:
    c = FailCriterion(hold_s=2.0, reinit=True)
    assert FailCriterion.from_dict({**c.to_dict(), "unknown": 1}) == c
