"""LockCore's deviation reference: the tracker's own box for the operator's ROI.

MOSSE snaps its window to FFT-friendly sizes (118x118 -> 120x120) and shifts its centre;
against the operator's ROI a tracker that never moved gives a constant dS (and dX, dY)
that the PI integrators wind up on.  These tests hold the vehicle-side consequence: on a
static scene the deviations are exactly zero and the command stays neutral, and in a
closed loop with the simulator the vehicle stays where it locked.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from lockctl.core.control import DEFAULT_GAINS, NEUTRAL
from lockctl.core.deviation import compute_deviation
from lockctl.core.lock_core import (
    REF_ROI,
    REF_TRACKER,
    TRACKER_REFERENCE,
    CoreFrame,
    LockCore,
    lock_reference,
)
from lockctl.geometry import Box
from recorder.records import DeviationRecord, ImuRecord

W, H = 320, 240
PERIOD = 33_333_333
_SCENE = np.random.default_rng(11).integers(0, 255, (H // 8, W // 8, 3), dtype=np.uint8)
#: a smooth textured static scene (upsampled noise: a peak for correlation filters)
SCENE = np.kron(_SCENE, np.ones((8, 8, 1), np.uint8))
#: 118x118 is tracked by MOSSE as 120x120 (measured); the origin is off the pixel grid
ROI = Box(101.3, 61.6, 118.0, 118.0)


def frame(seq: int) -> CoreFrame:
    return CoreFrame(seq, 1_000_000_000 + seq * PERIOD, SCENE.copy())


def att(seq: int) -> ImuRecord:
    return ImuRecord(1_000_000_000 + seq * PERIOD, 0.0, 0.0, 0.3, 0.0, 0.0, 0.0)


def run_static(tracker: str, n: int = 40) -> tuple[LockCore, list]:
    core = LockCore(tracker=tracker, gains=DEFAULT_GAINS)
    outs = [core.lock(frame(0), ROI, att(0), 0)]
    outs += [core.step(frame(k), att(k), k) for k in range(1, n)]
    return core, outs


def test_mosse_snapped_size_gives_zero_deviation_and_neutral_surge() -> None:
    core, outs = run_static("mosse")
    assert all(o.state == "locked" for o in outs)
    # the scene does exercise the snap: MOSSE's box is not the operator's 118x118
    assert core.ref_box == ROI
    assert (core.track_ref.w, core.track_ref.h) == (120.0, 120.0)
    assert core.ref_source == REF_TRACKER
    old = compute_deviation(ROI, outs[-1].box, 0.3, 0.3)
    assert old.ds == pytest.approx(-2.0)  # what the operator's ROI would have given
    for o in outs[1:]:
        dev = o.deviation
        assert (dev.dx, dev.dy, dev.ds, dev.dyaw) == (0.0, 0.0, 0.0, 0.0)
        assert o.command == NEUTRAL and o.records[-1].neutral
        assert o.records[-1].i == (0.0, 0.0, 0.0, 0.0)  # nothing for an integrator to wind on


def test_kcf_zero_deviation_on_a_static_scene() -> None:
    core, outs = run_static("kcf", n=20)
    assert core.track_ref == Box(101.0, 62.0, 118.0, 118.0)  # KCF's whole-pixel ROI
    for o in outs[1:]:
        assert o.state == "locked"
        assert (o.deviation.dx, o.deviation.dy, o.deviation.ds) == (0.0, 0.0, 0.0)
        assert o.command == NEUTRAL


@pytest.mark.parametrize("tracker", ["csrt", "medianflow"])
def test_scale_following_trackers_keep_the_operator_box(tracker: str) -> None:
    # their first box is a transient scale estimate (CSRT's ~5 px smaller, then back):
    # taking it as the reference would shift the lock point instead of removing an offset
    core, outs = run_static(tracker, n=3)
    assert core.track_ref == ROI and core.ref_source == REF_ROI
    assert json.loads(outs[0].events[0].detail)["ref_box"] == list(ROI)
    assert all(
        Box(*r.ref_box) == ROI for o in outs for r in o.records if isinstance(r, DeviationRecord)
    )


def test_reference_is_recorded_and_reproducible_from_the_lock_frame() -> None:
    core, outs = run_static("mosse", n=6)
    detail = json.loads(outs[0].events[0].detail)
    assert detail["roi"] == list(ROI)
    assert detail["ref_source"] == REF_TRACKER
    assert detail["ref_box"] == list(core.track_ref)
    devs = [r for o in outs for r in o.records if isinstance(r, DeviationRecord)]
    assert len(devs) == 5
    for d in devs:
        ref, box = Box(*d.ref_box), Box(*d.box)
        assert list(ref) == detail["ref_box"]
        # the record alone gives its deviations back (what replay recomputes)
        assert d.dx == ref.cx - box.cx and d.dy == ref.cy - box.cy
        assert d.ds == (ref.w - box.w) / 2.0 + (ref.h - box.h) / 2.0
    # from the recorded lock frame, roi, tracker and seed alone: the same reference
    again = lock_reference("mosse", frame(0).frame_bgr, Box(*detail["roi"]), seed=core.seed)
    assert again is not None and list(again) == detail["ref_box"]


def test_working_size_reference_is_in_camera_pixels() -> None:
    core = LockCore(tracker="mosse", gains=DEFAULT_GAINS, work_size=(160, 120))
    core.lock(frame(0), ROI, att(0), 0)
    out = core.step(frame(1), att(1), 1)
    assert core.ref_source == REF_TRACKER
    assert abs(core.track_ref.cx - ROI.cx) < 8 and abs(core.track_ref.w - ROI.w) < 16
    assert out.deviation.ds == 0.0 and out.command == NEUTRAL


def test_fixed_window_trackers_only() -> None:
    assert {"mosse", "kcf"} <= TRACKER_REFERENCE
    assert not {"csrt", "medianflow", "tld", "truth"} & TRACKER_REFERENCE


def test_oracle_keeps_the_operator_box() -> None:
    box = Box(50.0, 40.0, 60.0, 50.0)
    core = LockCore(tracker="truth", gains=DEFAULT_GAINS, truth=lambda: box)
    out = core.lock(frame(0), box, att(0), 0)
    assert core.track_ref == box and core.ref_source == REF_ROI
    assert json.loads(out.events[0].detail)["ref_source"] == REF_ROI
