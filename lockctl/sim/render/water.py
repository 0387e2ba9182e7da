"""Natural water movement: the pool's turbulence around the vehicle, and the tether's drag.

Turbulence.  The pool's circulation (inlet jets, the slow current of
:class:`~lockctl.sim.disturbance.Current`) is turbulent: Re = U L / nu = 0.03 x 0.5 / 1e-6
~ 15 000.  On top of the current the water around the vehicle therefore moves with a
seeded, band-limited random velocity in x, y and z (pool frame, m/s) and a random
rotation rate about the vertical (rad/s), each a von Karman spectrum
(:mod:`lockctl.sim.signals`):

- rms velocity ``turbulence_mps`` per axis (isotropic), integral length scale
  ``turbulence_scale_m``, carried past the vehicle by the current: integral time scale
  T = L / U with U = max(current, rms);
- the rotation: the difference of the cross-flow between bow and stern, over the
  vehicle's length l = 0.46 m.  With an exponential correlation of the velocity over
  distance, rms(dv) = sigma sqrt(2 (1 - exp(-l / L))), so the rotation's rms is
  rms(dv) / l (0.024 rad/s at the defaults), with time scale l / U.

The band is 0.002-2 Hz: below it the current already is the slow part; above it the
eddies are smaller than the vehicle and average out over its hull.  The sources of the
magnitudes are in docs/sim-world.md.  The physics turns the water's velocity into force
through the damping on the relative velocity and through the force that accelerates the
water (Froude-Krylov plus added mass: (rho V + m_a) dv_w/dt, rho V = m for a neutrally
buoyant vehicle).

Tether.  The tether hangs from the surface to the back of the vehicle; the water moving
past it drags on it, F = 1/2 rho C_d d L |U| U (a cylinder across the flow, C_d = 1.2 at
Re = U d / nu ~ 200), and the vehicle carries half of that at the tether's attachment,
0.23 m behind the yaw axis, which also gives a yaw torque (it weathervanes the vehicle
downstream).  The tether's own motion is not modelled: it is taken as still.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from lockctl.sim.signals import SpectralProcess, von_karman

RHO = 1000.0  # fresh water, kg/m^3
VEHICLE_LENGTH_M = 0.46  # BlueROV2 frame length (457 mm)
TETHER_CD = 1.2
TETHER_ARM_M = -0.23  # the tether penetrator, at the back of the frame
BAND_HZ = (0.002, 2.0)


class Flow(NamedTuple):
    """The water at the vehicle: velocity (pool frame, z down, m/s), its time derivative
    (m/s^2), the water's rotation rate about z (rad/s, clockwise +) and its derivative."""

    vx: float = 0.0
    vy: float = 0.0
    vz: float = 0.0
    ax: float = 0.0
    ay: float = 0.0
    az: float = 0.0
    r: float = 0.0
    r_rate: float = 0.0


STILL = Flow()


def yaw_sigma(sigma_mps: float, scale_m: float) -> float:
    """The rms rotation rate of the water over the vehicle's length (see the module doc)."""
    dv = sigma_mps * math.sqrt(2.0 * (1.0 - math.exp(-VEHICLE_LENGTH_M / scale_m)))
    return dv / VEHICLE_LENGTH_M


class Turbulence:
    """The seeded turbulent part of the water's motion (see the module doc)."""

    def __init__(self, seed: int, sigma_mps: float, scale_m: float, current_mps: float) -> None:
        carry = max(current_mps, sigma_mps, 0.005)
        t_lin = scale_m / carry
        t_yaw = VEHICLE_LENGTH_M / carry
        rng = np.random.default_rng([seed, 0x7B1E])
        self.sigma_mps = float(sigma_mps)
        self.sigma_yaw = yaw_sigma(sigma_mps, scale_m) if sigma_mps > 0 else 0.0
        self.process = SpectralProcess(
            rng,
            [von_karman(t_lin)] * 3 + [von_karman(t_yaw)],
            [sigma_mps] * 3 + [self.sigma_yaw],
            BAND_HZ,
        )

    def at(self, t_s: float, current_xy: tuple[float, float]) -> Flow:
        """The water at ``t_s``: the current plus the turbulence."""
        if self.process.silent:
            return Flow(current_xy[0], current_xy[1])
        v, a = self.process.value_and_rate(t_s)
        return Flow(
            current_xy[0] + float(v[0]),
            current_xy[1] + float(v[1]),
            float(v[2]),
            float(a[0]),
            float(a[1]),
            float(a[2]),
            float(v[3]),
            float(a[3]),
        )


class Tether:
    """Half the drag of the water on the tether, at the back of the vehicle."""

    def __init__(self, length_m: float, diameter_m: float) -> None:
        self.k = 0.5 * RHO * TETHER_CD * diameter_m * length_m * 0.5

    def wrench(self, flow: Flow, yaw: float) -> tuple[float, float, float]:
        """Body-frame (fx, fy, mz) for the horizontal water velocity of ``flow``."""
        if self.k == 0.0:
            return 0.0, 0.0, 0.0
        speed = math.hypot(flow.vx, flow.vy)
        fx_pool, fy_pool = self.k * speed * flow.vx, self.k * speed * flow.vy
        c, s = math.cos(yaw), math.sin(yaw)
        fx = c * fx_pool + s * fy_pool
        fy = -s * fx_pool + c * fy_pool
        return fx, fy, TETHER_ARM_M * fy
