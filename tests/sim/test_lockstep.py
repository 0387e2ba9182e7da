"""Lockstep: the autopilot and the world in virtual time, deterministic, ArduSub's rules."""

from __future__ import annotations

import math

import numpy as np
import pytest

from lockctl.errors import LockctlError
from lockctl.sim.config import SimConfig
from lockctl.sim.lockstep import Lockstep

FRAME_NS = 33_333_333


def _session(seed: int, frames: int = 90) -> tuple[list[np.ndarray], list]:
    sim = Lockstep(SimConfig(seed=seed, disturbance="with", disturb_start_s=0.5))
    sim.arm()
    sim.set_mode("ALT_HOLD")
    frames_out, truths = [], []
    for i in range(frames):
        sim.manual_control(200 if i < 30 else 0, -150, 500, 300 if i % 20 < 5 else 0)
        sim.advance(FRAME_NS)
        if i % 15 == 0:
            frames_out.append(sim.render())
            truths.append(sim.truth())
    return frames_out, truths


def test_same_seed_same_frames_and_poses_two_seeds_differ() -> None:
    fa, ta = _session(11)
    fb, tb = _session(11)
    fc, tc = _session(12)
    assert ta == tb
    assert all(np.array_equal(a, b) for a, b in zip(fa, fb, strict=True))
    assert ta != tc
    assert not any(np.array_equal(a, c) for a, c in zip(fa, fc, strict=True))


def test_yaw_stick_turns_in_alt_hold_and_depth_is_held() -> None:
    sim = Lockstep(SimConfig())
    assert sim.arm() and sim.armed
    sim.set_mode("ALT_HOLD")
    depth = sim.world.depth
    for _ in range(30):  # r = +500 for 3 s, as a ground station would send it at 10 Hz
        sim.manual_control(0, 0, 500, 500)
        sim.advance(100_000_000)
    assert sim.time_ns == 3_000_000_000
    assert math.degrees(sim.attitude().yaw) > 45.0  # turned right by a clear angle
    assert sim.attitude().yawspeed > 0.0
    assert abs(sim.world.depth - depth) < 0.03


def test_manual_control_from_another_system_changes_nothing() -> None:
    sim, twin = Lockstep(SimConfig()), Lockstep(SimConfig())
    for s in (sim, twin):
        s.arm()
        s.set_mode("MANUAL")
    for _ in range(20):
        assert not sim.manual_control(800, 0, 500, 800, sysid=200)
        assert sim.manual_control(0, 0, 500, 0)  # the real GCS keeps the failsafe fed
        assert twin.manual_control(0, 0, 500, 0)  # the same world without the intruder
        sim.advance(100_000_000)
        twin.advance(100_000_000)
    assert sim.world.state == twin.world.state
    assert abs(sim.world.yaw) < math.radians(10.0)  # only the water turned it
    assert abs(sim.world.state.x - sim.world.start.x) < 0.1  # only the slow water moved it


def test_pilot_failsafe_disarms_in_virtual_time() -> None:
    sim = Lockstep(SimConfig())
    sim.arm()
    sim.manual_control(0, 0, 500, 0)
    sent_at = sim.time_ns
    while sim.armed and sim.time_ns < sent_at + 10_000_000_000:
        sim.advance(50_000_000)
    assert not sim.armed
    timeout_ns = int(sim.autopilot.params["FS_PILOT_TIMEOUT"] * 1e9)
    assert sent_at + timeout_ns <= sim.time_ns <= sent_at + timeout_ns + 50_000_000
    assert any("Lost manual control" in text for _, _, text in sim.texts)


def test_advance_handles_remainders_and_bad_input() -> None:
    sim = Lockstep(SimConfig())
    sim.advance(FRAME_NS)
    sim.advance(FRAME_NS)
    assert sim.time_ns == 2 * FRAME_NS
    with pytest.raises(LockctlError, match="negative"):
        sim.advance(-1)
    with pytest.raises(LockctlError, match="unknown mode"):
        sim.set_mode("ACRO")
    record = sim.attitude()
    assert record.stamp_ns == sim.time_ns and record.yaw == sim.world.attitude()[2]
    assert record.yaw != sim.world.yaw  # ATTITUDE is the IMU's heading, not the truth
    assert abs(record.yaw - sim.world.yaw) < math.radians(5.0)
    assert sim.truth().time_ns == sim.time_ns
