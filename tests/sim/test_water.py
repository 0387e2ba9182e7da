"""Natural water movement and the IMU: seeded, deterministic, of the documented size."""

from __future__ import annotations

import math

import numpy as np

from lockctl.sim.config import SimConfig
from lockctl.sim.imu import Imu
from lockctl.sim.physics import Thrust
from lockctl.sim.render.water import Tether, Turbulence, yaw_sigma
from lockctl.sim.world import World

CALM = {"turbulence_mps": 0.0, "tether_length_m": 0.0}


def _flows(seed: int, times: np.ndarray) -> np.ndarray:
    turb = Turbulence(seed, 0.01, 0.5, 0.03)
    return np.array([turb.at(float(t), (0.0, 0.0)) for t in times])


def test_turbulence_is_deterministic_per_seed_and_changes_with_it() -> None:
    times = np.arange(0.0, 60.0, 0.37)
    a, b, c = _flows(3, times), _flows(3, times), _flows(4, times)
    assert np.array_equal(a, b)
    assert not np.allclose(a, c)
    assert np.abs(a[:, :3]).max() > 0.005  # it moves the water in x, y and z
    assert np.abs(a[:, 6]).max() > 0.01  # and turns it


def test_turbulence_has_the_documented_rms_and_rate() -> None:
    turb = Turbulence(0, 0.01, 0.5, 0.03)
    amp = turb.process.amp
    rms = np.sqrt((amp**2).sum(axis=1) / 2.0)
    assert np.allclose(rms[:3], 0.01)  # exactly sigma over the band
    assert math.isclose(rms[3], yaw_sigma(0.01, 0.5))
    assert 0.02 < yaw_sigma(0.01, 0.5) < 0.03  # 0.024 rad/s, docs/sim-world.md
    # the derivative is the derivative: a central difference agrees
    t, h = 12.3, 1e-4
    v, rate = turb.process.value_and_rate(t)
    numeric = (turb.process.value(t + h) - turb.process.value(t - h)) / (2 * h)
    assert np.allclose(rate, numeric, rtol=1e-4, atol=1e-9)
    assert np.array_equal(v, turb.process.value(t))


def test_tether_drag_weathervanes_downstream() -> None:
    from lockctl.sim.render.water import Flow

    tether = Tether(5.0, 0.0076)
    fx, fy, mz = tether.wrench(Flow(vx=0.03), 0.0)  # water flowing forward, along the nose
    assert fx > 0 and fy == 0 and mz == 0
    assert 0.005 < fx < 0.02  # ~10 mN at 3 cm/s
    fx, fy, mz = tether.wrench(Flow(vy=0.03), 0.0)  # a cross-flow to the right
    assert fy > 0 and mz < 0  # pulls the tail right: the nose turns left, into the flow
    assert Tether(0.0, 0.0076).wrench(Flow(vx=1.0), 0.0) == (0.0, 0.0, 0.0)


def test_passive_vehicle_moves_in_turbulence_and_not_in_still_water() -> None:
    moved, still = (
        World(SimConfig(seed=1, buoyancy_n=0.0)),
        World(SimConfig(seed=1, buoyancy_n=0.0, current_mps=0.0, **CALM)),
    )
    for _ in range(200):  # 20 s
        moved.step(0.1, Thrust())
        still.step(0.1, Thrust())
    s = moved.state
    assert math.radians(0.5) < abs(s.yaw) < math.radians(90.0)
    assert 0.005 < abs(s.z - moved.start.z) < 0.5
    assert still.state == still.start._replace(z=still.state.z) and still.state.z == still.start.z


def test_imu_errors_are_deterministic_per_seed_bounded_and_of_the_documented_size() -> None:
    cfg = SimConfig(seed=5)
    a, b, c = Imu(cfg), Imu(SimConfig(seed=5)), Imu(SimConfig(seed=6))
    times = range(0, 120 * 10**9, 7_000_000)
    ea = np.array([a.errors(t) for t in times])
    assert np.array_equal(ea, np.array([b.errors(t) for t in times]))
    assert not np.allclose(ea, np.array([c.errors(t) for t in times]))
    yaw, rate = np.degrees(ea[:, 0]), np.degrees(ea[:, 1])
    assert 0.0 < np.abs(yaw).max() < 5.0  # 1 deg bias, 0.1 deg noise
    assert 0.0 < np.abs(rate).max() < 0.2  # 0.01 deg/s bias, 0.022 deg/s noise
    # the noise is white at 2.5 ms: successive differences show its size
    step = np.array([a.errors(t) for t in range(0, 10**9, 2_500_000)])
    assert 0.05 < np.degrees(np.diff(step[:, 0])).std() / math.sqrt(2) < 0.2
    # a perfect IMU: all the figures 0
    perfect = Imu(
        SimConfig(
            imu_yaw_noise_deg=0, imu_yaw_bias_deg=0, imu_rate_noise_dps=0, imu_rate_bias_dps=0
        )
    )
    assert perfect.errors(123_456_789) == (0.0, 0.0)


def test_attitude_is_measured_and_truth_stays_true() -> None:
    world = World(SimConfig(seed=2))
    world.step(3.0, Thrust())
    s = world.state
    _, _, yaw, _, _, rate = world.attitude()
    assert yaw != s.yaw and abs(yaw - s.yaw) < math.radians(5.0)
    assert rate != s.r
    assert world.autopilot_input().yaw == yaw and world.autopilot_input().yaw_rate == rate
    assert world.truth().yaw == s.yaw
