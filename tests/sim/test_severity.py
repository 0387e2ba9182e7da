"""Severity in (0, 1]: fewer bubbles, a narrower and slower pole sweep, smaller pushes."""

from __future__ import annotations

import math

import numpy as np
import pytest

from lockctl.errors import LockctlError
from lockctl.sim.config import SimConfig
from lockctl.sim.physics import Thrust
from lockctl.sim.world import World

CALM = {"turbulence_mps": 0.0, "tether_length_m": 0.0}


def _bubble_world(severity: float) -> World:
    return World(SimConfig(disturbance="bubble", seed=3, severity=severity))


def test_lower_severity_fewer_bubbles_and_a_smaller_sweep() -> None:
    low, full = _bubble_world(0.25), _bubble_world(1.0)
    times = np.arange(0.5, 30.0, 0.25)
    count = {w: sum(w.bubbles.bubbles_at(float(t))[1].size for t in times) for w in (low, full)}
    assert 0 < count[low] < 0.5 * count[full]  # counted in the world's state
    sweep = {w: np.ptp([float(w.bubbles.pole_y(t)) for t in times]) for w in (low, full)}
    assert sweep[full] == pytest.approx(0.9, abs=0.02)  # +-0.45 m
    assert sweep[low] == pytest.approx(0.25 * sweep[full], rel=0.05)
    speed = {
        w: np.abs(np.diff([float(w.bubbles.pole_y(t)) for t in times])).max() for w in (low, full)
    }
    assert speed[low] < 0.5 * speed[full]  # slower too


def test_lower_severity_fewer_bubble_pixels_in_the_frames() -> None:
    calm = World(SimConfig(disturbance="no", seed=3, **CALM))
    drawn = {}
    for severity in (0.25, 1.0):
        world = World(SimConfig(disturbance="bubble", seed=3, severity=severity, **CALM))
        total = 0
        for t in (6.0, 6.0, 6.0):  # 6, 12 and 18 s in
            world.step(t, Thrust())
            if severity == 0.25:
                calm.step(t, Thrust())
            diff = np.abs(world.render().astype(int) - calm.render().astype(int)).max(axis=2)
            total += int((diff > 40).sum())
        drawn[severity] = total
    assert 0 < drawn[0.25] < drawn[1.0]


def test_pushes_scale_with_severity() -> None:
    moved = {}
    for severity in (0.25, 1.0):
        world = World(SimConfig(disturbance="with", buoyancy_n=0.0, severity=severity, **CALM))
        push = world.disturbance.pushes[2]  # surge+
        world.step(push.start_ns / 1e9, Thrust())
        x0 = world.state.x
        world.step((push.end_ns - push.start_ns) / 1e9, Thrust())
        moved[severity] = world.state.x - x0
        yaw = world.disturbance.pushes[0].displacement
        assert yaw == pytest.approx(math.radians(30.0 * severity))
    assert moved[1.0] == pytest.approx(0.30, rel=0.1)
    assert moved[0.25] == pytest.approx(0.075, rel=0.15)


@pytest.mark.parametrize("bad", [0.0, -0.5, 1.01, float("nan"), True])
def test_severity_outside_0_1_is_refused(bad: float) -> None:
    with pytest.raises(LockctlError, match="severity"):
        SimConfig(severity=bad)
