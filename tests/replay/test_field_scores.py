"""The field's scores (replay.metrics.field_scores) against the got10k toolkit's own
computations on the same boxes: OTB's success and precision curves
(``ExperimentOTB._calc_curves``), GOT-10k's AO, SR and success curve
(``ExperimentGOT10k._evaluate`` over ``rect_iou(..., bound=...)``).  A frame with no
tracker box is, for got10k, a box that overlaps nothing, far from the target: IoU 0 and
a centre error beyond every threshold, the OTB convention."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest
from got10k.experiments.got10k import ExperimentGOT10k
from got10k.experiments.otb import ExperimentOTB
from got10k.utils.metrics import center_error, rect_iou

from replay import metrics as M

W, H = 640.0, 480.0
FAR = (5000.0, 5000.0, 1.0, 1.0)  # got10k's stand-in for "no box"


def _got10k(boxes: np.ndarray, truth: np.ndarray, visible: np.ndarray) -> dict[str, float]:
    b = np.where(np.isnan(boxes).any(axis=1)[:, None], np.array(FAR), boxes)[visible]
    t = truth[visible]
    succ, prec = ExperimentOTB._calc_curves(
        SimpleNamespace(nbins_iou=21, nbins_ce=51), rect_iou(b, t), center_error(b, t)
    )
    bounded = rect_iou(b.copy(), t.copy(), bound=(W, H))
    ao, sr, _, curve = ExperimentGOT10k._evaluate(None, bounded, [])
    return {
        "success_auc": float(np.mean(succ)),
        "precision_20px": float(prec[20]),
        "ao": float(ao),
        "sr50": float(sr),
        "sr75": float(curve[75]),
    }


def _truth(n: int) -> np.ndarray:
    k = np.arange(n)
    return np.stack(
        [200 + 30 * np.sin(k / 20), 150 + 20 * np.cos(k / 30), 120 + 0 * k, 90 + 0 * k], axis=1
    )


def test_a_tracker_that_stops_after_10_frames_scores_near_0_as_got10k() -> None:
    truth = _truth(300)
    boxes = np.full((300, 4), math.nan)
    boxes[:10] = truth[:10] + [2.0, -1.0, 0.0, 0.0]  # tracked well, then stopped
    visible = np.ones(300, bool)
    ours = M.field_scores(boxes, truth, visible, (W, H))
    theirs = _got10k(boxes, truth, visible)
    assert ours["score_frames"] == 300
    assert ours["success_auc"] < 0.05 and ours["ao"] < 0.05  # 10 of 300 frames
    for key, value in theirs.items():
        assert ours[key] == pytest.approx(value, abs=1e-9), key
    # the old rule (only the frames with a box) gave this tracker the score of 10 frames
    assert M.success_auc(M.iou(boxes, truth)) > 0.8


def test_random_runs_equal_got10k() -> None:
    rng = np.random.default_rng(24)
    for _ in range(20):
        n = int(rng.integers(50, 400))
        truth = _truth(n)
        boxes = truth + rng.normal(0, 25, (n, 4))
        boxes[:, 2:] = np.abs(boxes[:, 2:]) + 1
        boxes[rng.random(n) < 0.1, 0] -= 300  # partly or wholly out of the frame
        boxes[rng.random(n) < 0.15] = math.nan  # no box: stopped, lost, coasting
        visible = rng.random(n) > 0.1
        ours = M.field_scores(boxes, truth, visible, (W, H))
        theirs = _got10k(boxes, truth, visible)
        assert ours["score_frames"] == visible.sum()
        for key, value in theirs.items():
            assert ours[key] == pytest.approx(value, abs=1e-9), key


def test_normalised_precision_by_hand() -> None:
    truth = np.array([[100.0, 100.0, 100.0, 50.0]] * 4)
    # centre off by 0, (10, 0) -> 0.1, (0, 10) -> 0.2, no box -> inf
    boxes = truth + np.array([[0, 0, 0, 0], [10, 0, 0, 0], [0, 10, 0, 0], [0, 0, 0, 0]], float)
    boxes[3] = math.nan
    s = M.field_scores(boxes, truth, np.ones(4, bool))
    # thresholds 0..0.5 in 51 steps: 0 passes all 51, 0.1 passes 41, 0.2 passes 31
    assert s["norm_precision"] == pytest.approx((51 + 41 + 31 + 0) / (4 * 51))
    assert s["precision_20px"] == pytest.approx(3 / 4)


def test_no_visible_frame_gives_no_score() -> None:
    s = M.field_scores(np.zeros((3, 4)), _truth(3), np.zeros(3, bool))
    assert s["score_frames"] == 0 and math.isnan(s["success_auc"])
