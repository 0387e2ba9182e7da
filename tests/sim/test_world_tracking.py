"""The rendered targets are trackable: OpenCV's KCF follows them for seconds while the
vehicle moves, and its box stays on the true box."""

from __future__ import annotations

import math

import cv2
import numpy as np
import pytest

from lockctl.geometry import Box
from lockctl.sim.config import SimConfig
from lockctl.sim.lockstep import Lockstep

FRAME_NS = 33_333_333


def _kcf():
    return cv2.legacy.TrackerKCF_create()  # opencv-contrib, a declared dependency


@pytest.mark.parametrize(("obj", "disturbance"), [("s", "no"), ("l", "no"), ("s", "bubble")])
def test_kcf_follows_the_target_while_the_vehicle_moves(obj: str, disturbance: str) -> None:
    sim = Lockstep(SimConfig(object=obj, disturbance=disturbance, seed=4))
    sim.arm()
    sim.set_mode("ALT_HOLD")
    sim.advance(FRAME_NS)
    frame = sim.render()
    start = sim.truth().box
    assert start is not None
    tracker = _kcf()
    tracker.init(frame, tuple(int(round(v)) for v in start))
    errors, ious, moved = [], [], []
    for i in range(90):  # 3 s: sway right, then yaw left, as an operator nudging it
        # r = -300: 20 us past ArduSub's 40 us yaw dead zone, ~11 deg/s (what -100 was before
        # the dead zone was modelled)
        sway, yaw = (150, 0) if i < 45 else (0, -300)
        sim.manual_control(0, sway, 500, yaw)
        sim.advance(FRAME_NS)
        frame = sim.render()
        truth = sim.truth()
        ok, raw = tracker.update(frame)
        assert truth.box is not None
        if disturbance == "no":
            assert ok, f"KCF lost the target at frame {i}"
        box = Box(*raw)
        errors.append(math.hypot(box.cx - truth.box.cx, box.cy - truth.box.cy))
        ious.append(box.iou(truth.box))
        moved.append(math.hypot(truth.box.cx - start.cx, truth.box.cy - start.cy))
    assert max(moved) > 40.0  # the target really moved across the image
    if disturbance == "no":
        # KCF keeps its first box size while the 3D target turns a little: some px of error
        assert np.median(errors) < 10.0 and max(errors) < 20.0
        assert min(ious) > 0.6
    else:  # the pole and bubbles get in the way: most frames still on target
        assert np.mean(np.array(ious) > 0.5) > 0.8
