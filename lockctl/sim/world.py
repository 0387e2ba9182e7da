"""The simulated world: a BlueROV2 in a pool with one target, stepped in virtual time.

``World(config)`` joins the physics (:mod:`lockctl.sim.physics`), the disturbances
(:mod:`lockctl.sim.disturbance`: the current always, the pushes in ``with``) and the
renderer (:mod:`lockctl.sim.render.scene`, plus the pole and bubbles of ``bubble``).  Time is
integer nanoseconds from 0, advanced only by :meth:`World.step`; the physics runs at the
fixed ``physics_hz`` whatever ``dt`` the caller steps by, and everything else
(current, pushes, bubbles, caustics, sensor noise) is a closed-form function of the seed
and the time.  So two worlds from equal configs, given the same thrust at the same
times, produce the same poses and bit-identical frames; render() changes nothing.

The vehicle starts facing +x in front of its object (see :func:`scene.start_camera`):
the camera 1.5 m from the structure's front face at 1.0 m depth, or 1.7 m from the
ladder at 0.5 m depth, the target in the middle of the frame.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from lockctl.errors import LockctlError
from lockctl.geometry import Box
from lockctl.sim import ardusub
from lockctl.sim.config import DISTURBANCES, SimConfig
from lockctl.sim.disturbance import Current, Disturbance
from lockctl.sim.imu import Imu
from lockctl.sim.physics import VEHICLES, PoolLimits, Thrust, Vehicle, VehicleState, Wrench
from lockctl.sim.render.bubbles import BubbleField
from lockctl.sim.render.camera_fx import CameraEffects
from lockctl.sim.render.scene import POOL, Camera, Scene, start_camera
from lockctl.sim.render.water import Flow, Tether, Turbulence

VISIBLE_FRACTION = 0.5
"""The target counts as visible when at least this fraction of its box is in the frame
and at most this fraction is hidden by the pole."""

FLOW_SAMPLE_NS = 20_000_000  # the water's motion is sampled every 20 ms (band <= 2 Hz)
_WALL_MARGIN_M = 0.35  # the vehicle's half length: its centre stays this far from walls


class Truth(NamedTuple):
    """Ground truth at ``time_ns``: the vehicle's pose (its centre, pool frame, NED-like),
    the target's true box clipped to the frame (None when no part of it is in view),
    whether it counts as visible, and the disturbance phase: "" when none, the push being
    applied in ``with`` ("yaw+", "surge-", ...), "pole" in ``bubble`` while the pole
    hides part of the target's box."""

    time_ns: int
    x: float
    y: float
    z: float
    roll: float
    pitch: float
    yaw: float
    box: Box | None
    visible: bool
    phase: str

    def record(self, frame_seq: int):
        """This truth as the recorder's TruthRecord for the frame ``frame_seq``."""
        from recorder.records import TruthRecord

        b = self.box
        box = (b.x, b.y, b.w, b.h) if b is not None else (0.0, 0.0, 0.0, 0.0)
        return TruthRecord(
            self.time_ns,
            frame_seq,
            self.x,
            self.y,
            self.z,
            self.roll,
            self.pitch,
            self.yaw,
            self.visible,
            box,
            self.phase,
        )


def _mix(*values: int) -> int:
    """A 64-bit integer hash (splitmix64 steps): the per-frame noise key."""
    h = 0x9E3779B97F4A7C15
    for value in values:
        h = (h ^ (value & 0xFFFFFFFFFFFFFFFF)) * 0xBF58476D1CE4E5B9 & 0xFFFFFFFFFFFFFFFF
        h ^= h >> 31
    return h


class World:
    """Physics + scene + disturbances of one session (see the module doc)."""

    def __init__(self, config: SimConfig) -> None:
        self.config = config
        self.params = VEHICLES[config.frame]
        self.scene = Scene(config)
        cx, cy, cz = start_camera(config.object, config)
        self.start = VehicleState(
            cx - self.params.camera_offset_m, cy, cz, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
        )
        limits = PoolLimits(
            _WALL_MARGIN_M,
            POOL.length - _WALL_MARGIN_M,
            -POOL.width / 2 + _WALL_MARGIN_M,
            POOL.width / 2 - _WALL_MARGIN_M,
            0.12,
            POOL.depth - 0.15,
        )
        self.vehicle = Vehicle(self.params, self.start, limits, config.buoyancy_n)
        self.current = Current(config.seed, config.current_mps)
        self.turbulence = Turbulence(
            config.seed, config.turbulence_mps, config.turbulence_scale_m, config.current_mps
        )
        self.tether = Tether(config.tether_length_m, config.tether_diameter_m)
        self._flow_key = -1
        self._flow = Flow()
        self.imu = Imu(config)
        self.camera_fx = CameraEffects(config, self.scene.intr.f)
        self._target_centre = self.scene.mesh.vertices[self.scene.mesh.target].mean(axis=0)
        self.bubbles = BubbleField(config.seed, (cx, cy, cz), config.severity)
        self.time_ns = 0
        self._phys_ns = 0
        self._step_ns = config.physics_step_ns
        self.last_thrust = Thrust()
        self.set_disturbance(config.disturbance, restart=False)

    # -- disturbances -------------------------------------------------------------------------
    def set_disturbance(self, name: str, *, restart: bool = True) -> None:
        """Switch the series; with ``restart`` the push schedule starts again from now."""
        if name not in DISTURBANCES:
            msg = f"unknown disturbance {name!r}: choose one of no, bubble, with"
            raise LockctlError(msg)
        self.disturbance_name = name
        origin = self.time_ns if restart else 0
        self.disturbance = Disturbance(self.config, self.params, name, origin)

    @property
    def disturbance_end_ns(self) -> int:
        """When the last push of the series is over (a run should last past it)."""
        return self.disturbance.end_ns

    # -- stepping -----------------------------------------------------------------------------
    def step(self, dt_s: float, thrust: Thrust) -> None:
        """Advance by ``dt_s`` seconds with ``thrust`` held (fixed physics sub-steps)."""
        if not math.isfinite(dt_s) or dt_s < 0:
            msg = f"step dt must be a non-negative number of seconds, not {dt_s!r}"
            raise LockctlError(msg)
        self.advance_ns(round(dt_s * 1e9), thrust)

    def advance_ns(self, dt_ns: int, thrust: Thrust) -> None:
        self.time_ns += int(dt_ns)
        self.last_thrust = thrust
        step_s = self._step_ns / 1e9
        while self._phys_ns + self._step_ns <= self.time_ns:
            t = self._phys_ns
            state = self.vehicle.state
            flow = self.flow_at(t)
            push = self.disturbance.wrench(t, state)
            tx, ty, tm = self.tether.wrench(flow, state.yaw)
            external = Wrench(push.fx + tx, push.fy + ty, push.fz, push.mz + tm)
            self.vehicle.step(step_s, thrust, external, (flow.vx, flow.vy), flow)
            self._phys_ns += self._step_ns

    def flow_at(self, t_ns: int) -> Flow:
        """The water at the vehicle at ``t_ns``: the current plus the turbulence, sampled
        on a fixed 20 ms grid of the world's time (the turbulence is band-limited to 2 Hz;
        a grid of absolute time keeps the result independent of how the world is stepped)."""
        key = t_ns // FLOW_SAMPLE_NS
        if key != self._flow_key:
            t_s = key * FLOW_SAMPLE_NS / 1e9
            self._flow = self.turbulence.at(t_s, self.current.at(t_s))
            self._flow_key = key
        return self._flow

    # -- state ----------------------------------------------------------------------------------
    @property
    def state(self) -> VehicleState:
        return self.vehicle.state

    @property
    def depth(self) -> float:
        return self.vehicle.state.z

    @property
    def yaw(self) -> float:
        return self.vehicle.state.yaw

    @property
    def yaw_rate(self) -> float:
        return self.vehicle.state.r

    def attitude(self) -> tuple[float, float, float, float, float, float]:
        """(roll, pitch, yaw, rollspeed, pitchspeed, yawspeed), rad and rad/s, NED, as ArduSub
        reports them (ATTITUDE): yaw and yaw rate with the IMU's errors (lockctl.sim.imu).
        The true ones are in ``state`` and ``truth()``."""
        s = self.vehicle.state
        yaw, rate = self.imu.read(self.time_ns, s.yaw, s.r)
        return s.roll, s.pitch, yaw, s.p, s.q, rate

    def autopilot_input(self) -> ardusub.VehicleState:
        """What ArduSub's sensors report: heading and rate (measured, as in attitude()),
        depth, climb rate (+ up), velocity."""
        s = self.vehicle.state
        yaw, rate = self.imu.read(self.time_ns, s.yaw, s.r)
        return ardusub.VehicleState(yaw, rate, s.z, -s.w, s.u, s.v)

    def camera(self) -> Camera:
        s = self.vehicle.state
        off = self.params.camera_offset_m
        return Camera(s.x + off * math.cos(s.yaw), s.y + off * math.sin(s.yaw), s.z, s.yaw)

    # -- outputs --------------------------------------------------------------------------------
    def render(self, *, show_target: bool = True) -> np.ndarray:
        """The camera frame now: BGR uint8 (height, width, 3).  Changes no state."""
        cam = self.camera()
        t_s = self.time_ns / 1e9
        img = self.scene.render_base(cam, t_s, show_target=show_target)
        if self.disturbance_name == "bubble":
            self.scene.draw_mesh(img, self.bubbles.pole_mesh(t_s), cam, t_s)
            self.bubbles.draw_bubbles(img, t_s, cam, self.scene.intr)
        img = self.camera_fx.apply(img, t_s, self.blur_px())
        return self.scene.finish(img, _mix(self.config.seed, self.time_ns))

    def blur_px(self) -> tuple[float, float]:
        """How far the picture moves during the exposure now (px, x right and y down)."""
        s = self.vehicle.state
        cam = self.camera()
        c = self._target_centre
        distance = math.dist((cam.x, cam.y, cam.z), (float(c[0]), float(c[1]), float(c[2])))
        v_cam = s.v + self.params.camera_offset_m * s.r
        return self.camera_fx.blur_px(s.r, v_cam, s.w, distance)

    def truth(self) -> Truth:
        s = self.vehicle.state
        cam = self.camera()
        full = self.scene.target_box(cam)
        box: Box | None = None
        visible = False
        phase = self.disturbance.phase(self.time_ns)
        if full is not None and full.area > 0:
            w, h = self.config.width, self.config.height
            x0, y0 = max(full.x, 0.0), max(full.y, 0.0)
            x1, y1 = min(full.x + full.w, float(w)), min(full.y + full.h, float(h))
            if x1 - x0 >= 1.0 and y1 - y0 >= 1.0:
                box = Box(x0, y0, x1 - x0, y1 - y0)
                visible = box.area >= VISIBLE_FRACTION * full.area
                if self.disturbance_name == "bubble":
                    hidden = self.bubbles.occlusion(full, self.time_ns / 1e9, cam, self.scene.intr)
                    visible = visible and hidden <= VISIBLE_FRACTION
                    phase = "pole" if hidden > 0.0 else phase
        return Truth(self.time_ns, s.x, s.y, s.z, s.roll, s.pitch, s.yaw, box, visible, phase)
