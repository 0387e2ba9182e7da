"""The simulated vehicle's step responses, beside ArduSub SITL's and the identified model's.

The probe is the one used against ArduPilot's ArduSub SITL (its measured figures are
copied, with their source, into docs/sim-vehicle.md): armed, a mode, then a
constant MANUAL_CONTROL at 20 Hz from sysid 255 (JS gain 0.5) for 3 s;

- yaw: the steady yaw rate after 3 s, ATTITUDE.yawspeed (the IMU's, as reported);
- heave: the mean descent rate over the 3 s, from the depth (GLOBAL_POSITION_INT).

The simulator runs in lockstep (``Lockstep``), with its defaults (turbulence, tether, IMU
errors), except that the pool's walls and floor are moved out of the way: from the
start depth a 0.96 m/s dive reaches the floor in about a second, so the heave probe runs
in open water.  ``predict_*`` integrate the identified single-axis model the simulator
is built on (Wu 2018, T200 thrust through the frame geometry: lockctl/sim/physics.py)
and the demand of ArduSub's rate loop, on their own, independently of the simulator.

Run: ``.venv/bin/python perf/sim_step_response.py`` (prints JSON; a few seconds).
"""

from __future__ import annotations

import json
import math
from typing import Any

from lockctl.sim.ardusub import yaw_control_in
from lockctl.sim.config import SimConfig
from lockctl.sim.lockstep import Lockstep
from lockctl.sim.physics import STANDARD, AxisParams, PoolLimits

PROBE_S = 3.0
PERIOD_NS = 50_000_000  # MANUAL_CONTROL at 20 Hz, as the SITL probe
GAIN = 0.5  # JS_GAIN_DEFAULT
#: ArduSub SITL (ArduPilot 90700977c5, frame vectored), as copied into docs/sim-vehicle.md
SITL = {
    ("yaw", "ALT_HOLD", 300): 16.1,
    ("yaw", "ALT_HOLD", 500): 33.6,
    ("yaw", "ALT_HOLD", 1000): 69.1,
    ("yaw", "MANUAL", 300): 23.5,
    ("yaw", "MANUAL", 500): 38.8,
    ("yaw", "MANUAL", 1000): 77.4,
    ("heave", "MANUAL", 300): 0.24,
    ("heave", "MANUAL", 0): 0.66,
}


def _open_water(sim: Lockstep) -> None:
    big = 1e6
    sim.world.vehicle.limits = PoolLimits(-big, big, -big, big, -big, big)


def simulate(axis: str, mode: str, stick: int, seed: int = 0) -> float:
    """The simulator's figure: deg/s of yaw rate, or m/s of mean descent."""
    sim = Lockstep(SimConfig(seed=seed))
    _open_water(sim)
    sim.arm()
    sim.set_mode(mode)
    z0 = sim.world.depth
    x, z, r = (0, stick, 0) if axis == "heave" else (0, 500, stick)
    for _ in range(round(PROBE_S * 1e9 / PERIOD_NS)):
        sim.manual_control(x, 0, z, r)
        sim.advance(PERIOD_NS)
    if axis == "yaw":
        return math.degrees(sim.attitude().yawspeed)
    return (sim.world.depth - z0) / PROBE_S


def _integrate(axis: AxisParams, force: float, seconds: float, dt: float = 1e-4) -> tuple:
    """(velocity at the end, mean velocity) of (m + m_a) dv/dt = F - (d_l + d_q |v|) v, RK4."""

    def acc(v: float) -> float:
        return (force - (axis.d_lin + axis.d_quad * abs(v)) * v) / axis.mass

    v = dist = 0.0
    for _ in range(round(seconds / dt)):
        k1 = acc(v)
        k2 = acc(v + 0.5 * dt * k1)
        k3 = acc(v + 0.5 * dt * k2)
        k4 = acc(v + dt * k3)
        dv = dt * (k1 + 2 * k2 + 2 * k3 + k4) / 6
        dist += dt * (v + 0.5 * dv)
        v += dv
    return v, dist / seconds


def predict(axis: str, mode: str, stick: int, buoyancy_n: float = 0.2) -> float:
    """The identified model's figure for the same probe (no turbulence, no IMU)."""
    if axis == "yaw":
        if mode == "MANUAL":  # norm_input: PWM 1500 + 0.4 gain r, no dead zone
            effort = 0.4 * GAIN * stick / 400.0
            return math.degrees(
                _integrate(STANDARD.yaw, effort * STANDARD.yaw.max_effort, PROBE_S)[0]
            )
        # ArduSub's rate loop holds its demand (the vehicle has the torque for it)
        return yaw_control_in(0.4 * GAIN * stick / 400.0) * 4.5 / 100.0
    thr = 0.8 * GAIN  # throttle PWM 1500 + (z - 500) 0.8 gain
    effort = -(stick - 500) * thr / 400.0  # down
    force = effort * STANDARD.heave.max_effort - buoyancy_n
    return _integrate(STANDARD.heave, force, PROBE_S)[1]


CASES = (
    ("yaw", "MANUAL", 300),
    ("yaw", "MANUAL", 500),
    ("yaw", "MANUAL", 1000),
    ("yaw", "ALT_HOLD", 300),
    ("yaw", "ALT_HOLD", 500),
    ("yaw", "ALT_HOLD", 1000),
    ("heave", "MANUAL", 300),
    ("heave", "MANUAL", 0),
)


def run(seeds: tuple[int, ...] = (0, 1, 2)) -> list[dict[str, Any]]:
    rows = []
    for axis, mode, stick in CASES:
        sims = [simulate(axis, mode, stick, seed) for seed in seeds]
        pred = predict(axis, mode, stick)
        sitl = SITL[(axis, mode, stick)]
        sim = sum(sims) / len(sims)
        rows.append(
            {
                "axis": axis,
                "mode": mode,
                "stick": stick,
                "unit": "deg/s" if axis == "yaw" else "m/s down",
                "sim": round(sim, 3),
                "sim_seeds": [round(s, 3) for s in sims],
                "predicted": round(pred, 3),
                "sitl": sitl,
                "sim_vs_sitl": round(sim / sitl - 1.0, 3),
                "sim_vs_predicted": round(sim / pred - 1.0, 3) if pred else None,
            }
        )
    return rows


if __name__ == "__main__":
    print(json.dumps(run(), indent=1))
