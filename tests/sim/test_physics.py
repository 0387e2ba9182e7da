"""Physics: terminal speeds from thrust and damping, thrust limits, coasting, buoyancy,
pool walls, the current; and the autopilot's ALT_HOLD / STABILIZE holds in lockstep."""

from __future__ import annotations

import math

import pytest

from lockctl.sim.config import SimConfig
from lockctl.sim.lockstep import Lockstep
from lockctl.sim.physics import STANDARD, PoolLimits, Thrust, Vehicle, VehicleState, Wrench
from lockctl.sim.world import World

_REST = VehicleState(5.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
_OPEN = PoolLimits(-100.0, 100.0, -100.0, 100.0, -100.0, 100.0)
_SEC = 1_000_000_000


def _drive(
    thrust: Thrust,
    seconds: float,
    *,
    buoyancy: float = 0.0,
    dt: float = 0.005,
    current=(0.0, 0.0),
    state=_REST,
) -> Vehicle:
    vehicle = Vehicle(STANDARD, state, _OPEN, buoyancy)
    for _ in range(round(seconds / dt)):
        vehicle.step(dt, thrust, Wrench(), current)
    return vehicle


def _terminal(axis) -> float:
    """Speed where full thrust equals linear + quadratic damping."""
    a, b, c = axis.d_quad, axis.d_lin, -axis.max_effort
    return (-b + math.sqrt(b * b - 4 * a * c)) / (2 * a)


@pytest.mark.parametrize("name", ["surge", "sway", "heave", "yaw"])
def test_full_thrust_reaches_the_damping_limited_speed(name: str) -> None:
    thrust = Thrust(**{name: 1.0})
    s = _drive(thrust, 20.0).state
    speed = {"surge": s.u, "sway": s.v, "heave": -s.w, "yaw": s.r}[name]
    assert speed == pytest.approx(_terminal(getattr(STANDARD, name)), rel=1e-3)


def test_thrust_is_limited_to_one() -> None:
    over = _drive(Thrust(3.0, -5.0, 2.0, -9.0), 5.0).state
    full = _drive(Thrust(1.0, -1.0, 1.0, -1.0), 5.0).state
    assert over == full
    assert 1.0 < full.u < 2.5  # a BlueROV2 does about 1.5 m/s flat out


def test_damping_stops_a_coasting_vehicle() -> None:
    moving = _REST._replace(u=1.0, r=1.0)
    speeds = []
    vehicle = Vehicle(STANDARD, moving, _OPEN, 0.0)
    for _ in range(6):
        for _ in range(100):
            vehicle.step(0.005, Thrust(), Wrench(), (0.0, 0.0))
        speeds.append(vehicle.state.u)
    assert all(a > b > 0 for a, b in zip(speeds, speeds[1:], strict=False))
    assert speeds[-1] < 0.25
    assert 0.3 < vehicle.state.x - 5.0 < 2.0  # it coasted, then came nearly to rest


def test_large_steps_stay_stable() -> None:
    fine = _drive(Thrust(0.5, 0.0, 0.0, 0.5), 10.0, dt=0.005).state
    coarse = _drive(Thrust(0.5, 0.0, 0.0, 0.5), 10.0, dt=0.1).state
    assert math.isfinite(coarse.x)
    assert coarse.u == pytest.approx(fine.u, rel=0.02)


def test_positive_buoyancy_floats_up_and_current_carries() -> None:
    floating = _drive(Thrust(), 10.0, buoyancy=0.2).state
    assert floating.z < _REST.z - 0.1
    carried = _drive(Thrust(), 60.0, current=(0.05, 0.0), state=_REST._replace(yaw=1.0)).state
    assert carried.x - _REST.x == pytest.approx(0.05 * 60.0, rel=0.1)
    assert abs(carried.y) < 0.05


def test_walls_stop_the_vehicle() -> None:
    world = World(SimConfig())
    for _ in range(400):
        world.step(0.05, Thrust(1.0, 0.0, -1.0, 0.0))
    s = world.state
    assert s.x == world.vehicle.limits.x_max and s.u == 0.0
    assert s.z == world.vehicle.limits.z_max


def test_world_current_drifts_a_passive_vehicle_slowly() -> None:
    world = World(SimConfig(buoyancy_n=0.0, current_mps=0.03, seed=5))
    for _ in range(300):
        world.step(0.1, Thrust())
    s = world.state
    moved = math.hypot(s.x - world.start.x, s.y - world.start.y)
    assert 0.3 < moved < 0.03 * 30.0 * 1.05


def _held(mode: str, seconds: float, config: SimConfig) -> Lockstep:
    sim = Lockstep(config)
    sim.arm()
    sim.set_mode(mode)
    for _ in range(round(seconds * 10)):
        sim.manual_control(0, 0, 500, 0)
        sim.advance(100_000_000)
    return sim


def test_alt_hold_holds_depth_against_buoyancy_and_heave_pushes() -> None:
    cfg = SimConfig(disturbance="with", buoyancy_n=0.5)
    held = _held("ALT_HOLD", 50.0, cfg)
    manual = _held("MANUAL", 50.0, cfg)
    start = held.world.start.z
    assert abs(held.world.depth - start) < 0.05
    assert manual.world.depth < start - 0.3  # without the hold it floats up


def test_stabilize_returns_to_its_heading_after_the_yaw_push() -> None:
    # still water (no turbulence, no tether): the push's own effect, free and held
    cfg = SimConfig(disturbance="with", turbulence_mps=0.0, tether_length_m=0.0)
    push = World(cfg).disturbance.pushes[0]
    during = _held("STABILIZE", push.end_ns / _SEC, cfg)
    assert math.degrees(during.world.yaw) == pytest.approx(30.0, abs=3.0)  # the pole wins
    held = _held("STABILIZE", push.end_ns / _SEC + 4.0, cfg)
    free = _held("MANUAL", push.end_ns / _SEC + 4.0, cfg)
    assert abs(held.world.yaw) < math.radians(3.0)  # the heading hold brought it back
    assert free.world.yaw > math.radians(25.0)


def test_alt_hold_throttle_climbs_at_pilot_speed() -> None:
    sim = Lockstep(SimConfig(buoyancy_n=0.0))
    sim.arm()
    sim.set_mode("ALT_HOLD")
    start = sim.world.depth
    for _ in range(20):  # full throttle up for 2 s
        sim.manual_control(0, 0, 1000, 0)
        sim.advance(100_000_000)
    climbed = start - sim.world.depth
    # JS gain 0.5 halves the stick: climb demand ~ 0.5 of PILOT_SPEED_UP (0.5 m/s) minus lag
    assert 0.1 < climbed < 1.0
