"""Rigid-body motion of a BlueROV2 in surge, sway, heave and yaw.

Model (Fossen's equations, body frame, with the BlueROV2 identification studies'
diagonal hydrodynamics cited below)::

    (m + m_a) dv/dt = tau_thrust + tau_ext + tau_buoyancy - (d_lin + d_quad |v_r|) v_r
                      + (m + m_a) dv_w/dt + tau_coupling

with ``v_r`` the velocity relative to the water (the current and the turbulence of
:mod:`lockctl.sim.render.water` enter there), ``(m + m_a) dv_w/dt`` the force that accelerates
the water around a neutrally buoyant body (Froude-Krylov plus added mass; in surge, sway
and heave: the water's rotation acts on yaw through the damping only), and
``tau_coupling`` the horizontal rigid-body Coriolis-centripetal terms (Fossen 2011,
"Handbook of Marine Craft Hydrodynamics and Motion Control", eq. 6.43, on the relative
velocity as his Property 10.1 allows)::

    X += m v_r r      Y -= m u_r r

so a vehicle that turns while moving keeps its momentum in the pool, instead of its
velocity turning with its nose.  Left out, with the reasons (docs/sim-world.md):

- the added-mass Coriolis terms, whose yaw part is the Munk moment
  N = -(a_v - a_u) u_r v_r.  Alone, without the viscous cross-flow terms (N_v, N_r of
  the frame's lateral area) that counter it on a real hull and that neither
  identification below has, it makes the vehicle directionally unstable: at full surge
  with no yaw thrust it spun up to 2.6 rad/s within 20 s, where a BlueROV2 in MANUAL
  runs straight;
- thrust coupled across axes (e.g. sway thrust giving a yaw moment): the vectored
  frame's four horizontal thrusters sit symmetrically about the centre (ArduSub's motor
  matrix for it is symmetric) and neither identification found off-diagonal terms.
Roll and pitch are held level: the BlueROV2's centre of buoyancy sits well
above its centre of gravity (it is passively stable in roll and pitch) and
ArduSub's stabilising modes hold them; modelling them would only tilt the
camera by a fraction of a degree.

Frames: pool frame x forward/north, y right/east, z down (depth positive); yaw
clockwise seen from above (NED), 0 = looking along +x.  Body velocities u
(surge, forward +), v (sway, right +), w (heave, DOWN +, as in NED) and r (yaw
rate, clockwise +).

:class:`Thrust` is what the autopilot outputs, normalised per axis to -1..1
where 1.0 is the vehicle's maximum force (torque) on that axis with the
thrusters saturated.  Its ``heave`` is positive UP (ascend), like ArduSub's
throttle (MANUAL_CONTROL z > 500 climbs); the physics turns it into a NED
force with the sign flipped.  All other axes follow the body frame.

Parameter sources:
- Wu, C.-J. (2018), "6-DoF Modelling and Control of a Remotely Operated
  Vehicle", MSc thesis, Flinders University: identified added mass, linear and
  quadratic damping of the standard BlueROV2 (the values most BlueROV2
  simulators ship, e.g. the bluerov2 Gazebo models).
- von Benzon, M. et al. (2022), "An Open-Source Benchmark Simulator: Control of
  a BlueROV2 Underwater Robot", J. Mar. Sci. Eng. 10(12):1898: mass, inertia,
  added mass and damping of the BlueROV2 Heavy, and thruster positions.
- Blue Robotics T200 datasheet: max thrust 3.71/2.92 kgf (forward/reverse) at
  12 V and 5.25/4.10 kgf at 16 V; at the 14.8 V of the 4S battery about
  4.5/3.5 kgf.  A manoeuvre runs some thrusters forward and some reversed, so
  we take the mean, 4.0 kgf = 39 N per thruster.
- Geometry: four horizontal thrusters vectored at 45 deg give surge and sway
  4 cos45 x 39 N = 111 N; yaw arm |l_x sin45 + l_y cos45| with the thrusters at
  (+-0.156, +-0.111) m is 0.189 m, so 4 x 39 N x 0.189 m = 29.5 N m; heave two
  (standard) or four (Heavy) vertical thrusters, 78 N or 157 N.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

from lockctl.sim.render.water import Flow

_KGF = 9.80665
_THRUSTER_N = 4.0 * _KGF  # mean of forward and reverse T200 thrust at 14.8 V
_COS45 = math.cos(math.radians(45.0))
_YAW_ARM_M = _COS45 * (0.156 + 0.111)


class Thrust(NamedTuple):
    """Normalised body-frame efforts, each -1..1 (clipped): 1.0 = the axis' maximum.

    surge + forward, sway + right, heave + UP (ascend, like ArduSub's throttle),
    yaw + clockwise seen from above (turn right).
    """

    surge: float = 0.0
    sway: float = 0.0
    heave: float = 0.0
    yaw: float = 0.0


NEUTRAL_THRUST = Thrust(0.0, 0.0, 0.0, 0.0)


class Wrench(NamedTuple):
    """External body-frame force (N) and yaw torque (N m), NED signs (fz + pushes down)."""

    fx: float = 0.0
    fy: float = 0.0
    fz: float = 0.0
    mz: float = 0.0


class AxisParams(NamedTuple):
    """One axis: rigid inertia, added mass, linear and quadratic damping, max effort."""

    inertia: float  # kg or kg m^2
    added: float  # kg or kg m^2 (magnitude of the added-mass derivative)
    d_lin: float  # N s/m or N m s/rad
    d_quad: float  # N s^2/m^2 or N m s^2/rad^2
    max_effort: float  # N or N m at normalised thrust 1.0

    @property
    def mass(self) -> float:
        return self.inertia + self.added


@dataclass(frozen=True)
class VehicleParams:
    """Per-axis parameters of one BlueROV2 configuration (see the module doc for sources)."""

    name: str
    surge: AxisParams
    sway: AxisParams
    heave: AxisParams
    yaw: AxisParams
    # The camera sits in the front of the main tube, ahead of the yaw axis: a
    # turn therefore also moves the camera sideways (parallax), as on the real
    # vehicle.
    camera_offset_m: float = 0.15


# Standard BlueROV2 (6 thrusters): Wu 2018 hydrodynamics, 11.5 kg, Iz 0.16 kg m^2.
STANDARD = VehicleParams(
    name="standard",
    surge=AxisParams(11.5, 5.5, 4.03, 18.18, 4 * _COS45 * _THRUSTER_N),
    sway=AxisParams(11.5, 12.7, 6.22, 21.66, 4 * _COS45 * _THRUSTER_N),
    heave=AxisParams(11.5, 14.57, 5.18, 36.99, 2 * _THRUSTER_N),
    yaw=AxisParams(0.16, 0.12, 0.07, 1.55, 4 * _THRUSTER_N * _YAW_ARM_M),
)

# BlueROV2 Heavy (8 thrusters): von Benzon et al. 2022, 13.5 kg, Iz 0.37 kg m^2.
HEAVY = VehicleParams(
    name="heavy",
    surge=AxisParams(13.5, 6.36, 13.7, 141.0, 4 * _COS45 * _THRUSTER_N),
    sway=AxisParams(13.5, 7.12, 0.0, 217.0, 4 * _COS45 * _THRUSTER_N),
    heave=AxisParams(13.5, 18.69, 33.0, 190.0, 4 * _THRUSTER_N),
    yaw=AxisParams(0.37, 0.22, 0.0, 1.5, 4 * _THRUSTER_N * _YAW_ARM_M),
)

VEHICLES = {"standard": STANDARD, "heavy": HEAVY}


class VehicleState(NamedTuple):
    """Pose in the pool frame and velocities in the body frame (see the module doc).

    p, q (roll and pitch rates) are kept for ATTITUDE messages; they stay 0.
    """

    x: float
    y: float
    z: float
    roll: float
    pitch: float
    yaw: float
    u: float
    v: float
    w: float
    p: float
    q: float
    r: float

    @property
    def depth(self) -> float:
        return self.z


def axis_step(v: float, force: float, v_water: float, axis: AxisParams, dt: float) -> float:
    """Advance one axis' velocity by ``dt``: explicit in the force, implicit in damping.

    Treating damping implicitly (dividing by 1 + dt d/m) keeps the step stable
    for any dt while matching explicit Euler to first order.
    """
    rel = v - v_water
    damp = axis.d_lin + axis.d_quad * abs(rel)
    rel_new = (rel + dt * force / axis.mass) / (1.0 + dt * damp / axis.mass)
    return rel_new + v_water


def _clip1(value: float) -> float:
    return -1.0 if value < -1.0 else 1.0 if value > 1.0 else float(value)


def wrap_pi(angle: float) -> float:
    """Wrap an angle to [-pi, pi)."""
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


@dataclass(frozen=True)
class PoolLimits:
    """Where the vehicle's centre may go: inside the pool, clear of walls, floor and surface."""

    x_min: float
    x_max: float
    y_min: float
    y_max: float
    z_min: float
    z_max: float


class Vehicle:
    """The integrator: semi-implicit Euler (velocities first, then positions)."""

    def __init__(
        self, params: VehicleParams, start: VehicleState, limits: PoolLimits, buoyancy_n: float
    ) -> None:
        self.params = params
        self.state = start
        self.limits = limits
        self.buoyancy_n = buoyancy_n

    def step(
        self,
        dt: float,
        thrust: Thrust,
        external: Wrench,
        current_xy: tuple[float, float],
        flow: Flow | None = None,
    ) -> VehicleState:
        """One step; ``flow`` (the current plus turbulence) replaces ``current_xy`` if given."""
        s = self.state
        p = self.params
        if flow is None:
            flow = Flow(current_xy[0], current_xy[1])
        cos_y, sin_y = math.cos(s.yaw), math.sin(s.yaw)
        # The water's velocity and acceleration are in the pool frame; seen in the body frame.
        cu = cos_y * flow.vx + sin_y * flow.vy
        cv = -sin_y * flow.vx + cos_y * flow.vy
        au = cos_y * flow.ax + sin_y * flow.ay
        av = -sin_y * flow.ax + cos_y * flow.ay
        ur, vr = s.u - cu, s.v - cv
        m = p.surge.inertia
        fx = _clip1(thrust.surge) * p.surge.max_effort + external.fx
        fy = _clip1(thrust.sway) * p.sway.max_effort + external.fy
        # Thrust.heave is positive up; NED z is positive down; buoyancy lifts.
        fz = -_clip1(thrust.heave) * p.heave.max_effort + external.fz - self.buoyancy_n
        mz = _clip1(thrust.yaw) * p.yaw.max_effort + external.mz
        fx += p.surge.mass * au + m * vr * s.r
        fy += p.sway.mass * av - m * ur * s.r
        fz += p.heave.mass * flow.az
        u = axis_step(s.u, fx, cu, p.surge, dt)
        v = axis_step(s.v, fy, cv, p.sway, dt)
        w = axis_step(s.w, fz, flow.vz, p.heave, dt)
        r = axis_step(s.r, mz, flow.r, p.yaw, dt)
        yaw = wrap_pi(s.yaw + r * dt)
        x = s.x + (cos_y * u - sin_y * v) * dt
        y = s.y + (sin_y * u + cos_y * v) * dt
        z = s.z + w * dt
        x, u, v = self._stop_at(x, self.limits.x_min, self.limits.x_max, u, v)
        y, u, v = self._stop_at(y, self.limits.y_min, self.limits.y_max, u, v)
        if not self.limits.z_min <= z <= self.limits.z_max:
            z = min(max(z, self.limits.z_min), self.limits.z_max)
            w = 0.0
        self.state = VehicleState(x, y, z, 0.0, 0.0, yaw, u, v, w, 0.0, 0.0, r)
        return self.state

    @staticmethod
    def _stop_at(
        pos: float, low: float, high: float, u: float, v: float
    ) -> tuple[float, float, float]:
        # Touching a wall stops the vehicle (a soft pool wall, no bounce).
        if low <= pos <= high:
            return pos, u, v
        return min(max(pos, low), high), 0.0, 0.0
