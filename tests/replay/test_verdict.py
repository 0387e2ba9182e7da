"""The verdict (replay.verdict) apart from the stop: from the truth in the simulator,
the stop or the error rule without it; and the detector's stops classed by the truth."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pandas as pd

from lockctl.geometry import Box
from replay.bench.rows import run_summary
from replay.verdict import Stop, displacement_bound_m, truth_verdict, without_truth

FPS = 30
N = 300  # 10 s after the lock
STAMPS = (np.arange(N) * 1e9 / FPS).astype(np.int64)
SEQS = np.arange(1, N + 1)


def test_a_target_out_of_view_for_2_s_is_a_verdict_fail_and_a_missed_loss() -> None:
    vis = np.ones(N, bool)
    vis[90:150] = False  # 2 s from t = 3 s
    iou = np.where(vis, 0.8, np.nan)
    v = truth_verdict(SEQS, STAMPS, vis, iou, None)
    assert v.system_fail and v.tracker_fail and v.tracker_reason == "out_of_view"
    assert 90 + 30 <= v.system_frame - 1 <= 90 + 32  # after 1 s out of view
    assert v.missed_loss and v.stop_class == ""  # nothing stopped the lock


def test_a_coast_pause_catches_the_loss() -> None:
    """A coasting lock paused at the loss and stopped on its timeout later: caught."""
    vis = np.ones(N, bool)
    vis[90:] = False
    iou = np.where(vis, 0.8, np.nan)
    late = Stop(int(SEQS[170]), "coast_timeout", 0.0, False)
    assert truth_verdict(SEQS, STAMPS, vis, iou, late).missed_loss
    assert not truth_verdict(SEQS, STAMPS, vis, iou, late, paused=int(SEQS[95])).missed_loss


def test_a_short_excursion_is_not_a_fail() -> None:
    vis = np.ones(N, bool)
    vis[90:105] = False  # 0.5 s
    iou = np.where(vis, 0.8, np.nan)
    assert not truth_verdict(SEQS, STAMPS, vis, iou, None).system_fail


def test_no_overlap_for_longer_than_a_second_is_a_tracker_fail() -> None:
    iou = np.full(N, 0.7)
    iou[100:200] = 0.0
    v = truth_verdict(SEQS, STAMPS, np.ones(N, bool), iou, None)
    assert v.tracker_fail and v.tracker_reason == "no_overlap"


def test_a_stop_of_a_good_track_is_a_system_fail_not_a_tracker_fail() -> None:
    iou = np.full(N, 0.9)
    iou[60:] = np.nan  # stopped at frame 61: no box held after
    stop = Stop(int(SEQS[59]), "tracker", 0.95, True)
    v = truth_verdict(SEQS, STAMPS, np.ones(N, bool), iou, stop)
    assert v.system_fail and v.system_reason == "tracker" and not v.tracker_fail
    assert v.stop_class == "false" and not v.missed_loss


def test_a_stop_at_iou_0_is_right_and_a_tracker_fail() -> None:
    iou = np.full(N, 0.8)
    iou[58:60] = 0.0
    iou[60:] = np.nan
    stop = Stop(int(SEQS[59]), "jump", 0.0, True)
    v = truth_verdict(SEQS, STAMPS, np.ones(N, bool), iou, stop)
    assert v.stop_class == "right" and v.tracker_fail and v.tracker_reason == "lost (jump)"
    assert not v.missed_loss


def test_after_a_stop_the_drift_is_the_systems_not_the_trackers() -> None:
    vis = np.ones(N, bool)
    vis[100:] = False  # the unheld vehicle drifts away after the stop
    iou = np.where(np.arange(N) < 60, 0.9, np.nan)
    v = truth_verdict(SEQS, STAMPS, vis, iou, Stop(int(SEQS[59]), "shrink", 0.3, True))
    assert v.system_fail and not v.tracker_fail and v.stop_class == "unclear"


def test_without_truth_the_stop_or_the_error_rule_is_the_verdict() -> None:
    assert not without_truth(None).system_fail
    v = without_truth((40, "error"))
    assert v.kind == "stop+error" and v.system_fail and v.tracker_reason == "error"


def test_the_bench_row_fails_a_vehicle_that_drifted_beyond_the_bound() -> None:
    """Through the bench's own builder: a lock that held its box on the target while
    the vehicle was truly displaced farther than the bound (Boosting's seed 0, issue 24)."""
    truth = Box(260.0, 180.0, 120.0, 120.0)
    k = np.arange(N + 1)
    drift = np.minimum(k / FPS * 0.2, 1.2)  # 20 cm/s up to 1.2 m
    df = pd.DataFrame(
        {
            "frame_seq": k,
            "stamp_ns": (k * 1e9 / FPS).astype(np.int64),
            "processed": k > 0,
            "x": np.where(k > 0, truth.x, math.nan),
            "y": truth.y,
            "w": truth.w,
            "h": truth.h,
            "truth_x": truth.x,
            "truth_y": truth.y,
            "truth_w": truth.w,
            "truth_h": truth.h,
            "truth_visible": True,
            "position_error_px": 0.0,
            "yaw_error_rad": 0.0,
            "true_position_error_m": drift,
            "true_yaw_error_rad": 0.0,
            "state": "locked",
        }
    )
    spec = SimpleNamespace(
        name=SimpleNamespace(filename="no-disturb-s-kcf.mcap", stem="no-disturb-s-kcf"),
        disturbance="no",
        object="s",
        repeat=1,
        tracker="kcf",
        seed=0,
        duration_s=10.0,
        cost_ms=3.8,
    )
    row = run_summary(spec, df, None, 0, N + 1, FPS, truth, (640.0, 480.0), None).row()
    assert displacement_bound_m("s") == 0.75
    assert row["fail"] and row["fail_reason"] == "displaced" and row["tracker_fail"]
    first_far = int(np.flatnonzero(drift > 0.75)[0])
    assert row["first_failed_frame"] == first_far + 3 * FPS + 1  # beyond it for over 3 s
    assert row["success_auc"] == 20 / 21 and not row["stopped"]
    # the box held the object all along: the vehicle moved, the tracker did not lose it
    assert row["lost_object"] is False and row["lost_object_reason"] == ""
    # a push carries a held vehicle past the bound for a moment: not a failure
    df["true_position_error_m"] = np.where((k > 100) & (k < 130), 0.8, 0.05)
    row = run_summary(spec, df, None, 0, N + 1, FPS, truth, (640.0, 480.0), None).row()
    assert not row["fail"]
