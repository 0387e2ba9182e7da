"""The water current and the paper's push protocol.

The current (all three series, including ``no``: the paper's "natural drift, water
movement"): a horizontal flow in the pool frame whose speed wanders between 0.5 and 1.0
times ``current_mps`` and whose direction wanders +-50 deg around a seeded heading, both
as sums of slow sines (periods 40-150 s), like the slow circulation of an indoor pool.
It is a closed-form function of time.

The pushes (series ``with``): the paper's fixed sequence yaw + then -, surge + then -,
sway + then -, heave + then -, "about 30 deg and 30 cm", done in the pool by a person
with a pole.  Here the pole is a stiff, damped contact that holds the vehicle for the
push (as if hooked onto its frame, so that it also stops it at the end instead of
letting it coast on): over ``push_duration_s`` its tip moves smoothly (a raised cosine)
from where the vehicle was when the push began to ``push_distance_m`` (or
``push_angle_deg``) further along the axis, taking the vehicle with it; then it lets go,
and ``push_pause_s`` of quiet follows.  The contact overpowers the thrusters: at full
opposing thrust the vehicle lags the tip by about 6 cm or 3 deg, and the force is capped
at 2.5 times the axis' maximum thrust.  So the vehicle is displaced by about the paper's
amounts whatever the autopilot or the controller do; rejecting the displacement once the
pole is gone is their job.  Each displacement is relative to the pose at the start of
its push: the ``-`` push of a pair moves the vehicle back from wherever the controller
got it to.  Directions are fixed in the pool when a push begins: surge along the heading
then, sway across it, heave vertical.  Signs: surge + forward, sway + right, heave + UP,
yaw + clockwise seen from above (the Thrust conventions).
The sequence runs once, starting ``disturb_start_s`` after the schedule origin.
``SimConfig.severity`` in (0, 1] scales every push's displacement (1.0: the paper's).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from lockctl.disturbance_schedule import PHASES, push_steps
from lockctl.sim.config import SimConfig
from lockctl.sim.physics import VehicleParams, VehicleState, Wrench, wrap_pi

__all__ = ["PHASES", "Current", "Disturbance", "Push"]

_FORCE_CAP = 2.5  # the pole's force limit, in multiples of the axis' maximum thrust
_LAG = {"yaw": math.radians(3.0), "other": 0.06}  # tip-to-vehicle lag at full thrust


class Push(NamedTuple):
    """One scheduled push: its phase name, start and end (ns, world time), displacement."""

    phase: str
    start_ns: int
    end_ns: int
    displacement: float  # m, or rad for yaw; signed

    @property
    def axis(self) -> str:
        return self.phase[:-1]


class Current:
    """The slow, seeded, horizontal water current (pool frame, m/s)."""

    def __init__(self, seed: int, speed_mps: float) -> None:
        rng = np.random.default_rng([seed, 0xC0FFEE])
        self.speed = float(speed_mps)
        self.heading = float(rng.uniform(-math.pi, math.pi))
        # (period s, phase) for the speed and two direction terms
        self._terms = [
            (float(rng.uniform(60.0, 150.0)), float(rng.uniform(0.0, 2.0 * math.pi)))
            for _ in range(3)
        ]
        self._terms[1] = (float(rng.uniform(40.0, 90.0)), self._terms[1][1])

    def at(self, t_s: float) -> tuple[float, float]:
        (p0, f0), (p1, f1), (p2, f2) = self._terms
        speed = self.speed * (0.75 + 0.25 * math.sin(2.0 * math.pi * t_s / p0 + f0))
        heading = (
            self.heading
            + math.radians(35.0) * math.sin(2.0 * math.pi * t_s / p1 + f1)
            + math.radians(15.0) * math.sin(2.0 * math.pi * t_s / p2 + f2)
        )
        return speed * math.cos(heading), speed * math.sin(heading)


class _Contact(NamedTuple):
    """The pole on one axis: spring k, damper c (critical), force cap."""

    k: float
    c: float
    cap: float


class Disturbance:
    """The schedule of one series (``no``, ``bubble`` or ``with``) from an origin time.

    Stateful only during a push: it remembers the pose at the push's start (the anchor)."""

    def __init__(
        self, config: SimConfig, vehicle: VehicleParams, name: str, origin_ns: int = 0
    ) -> None:
        self.name = name
        self.origin_ns = origin_ns
        self.pushes: tuple[Push, ...] = ()
        self._anchor: tuple[int, VehicleState] | None = None
        self._contacts: dict[str, _Contact] = {}
        if name != "with":
            return
        dt = 1.0 / config.physics_hz
        for axis in ("surge", "sway", "heave", "yaw"):
            p = getattr(vehicle, axis)
            lag = _LAG["yaw" if axis == "yaw" else "other"]
            # stiff enough to lag only `lag` behind at full opposing thrust, but with a
            # natural frequency the fixed step integrates stably (omega dt <= 0.5)
            k = min(2.0 * p.max_effort / lag, p.mass * (0.5 / dt) ** 2)
            c = 2.0 * math.sqrt(k * p.mass)
            self._contacts[axis] = _Contact(k, c, _FORCE_CAP * p.max_effort)
        # the one schedule (lockctl.disturbance_schedule), also cued to the operator by
        # rovlock live; severity scales the pushes (docs/sim-world.md)
        dur_ns = round(config.push_duration_s * 1e9)
        step_ns = dur_ns + round(config.push_pause_s * 1e9)
        start = origin_ns + round(config.disturb_start_s * 1e9)
        steps = push_steps(
            start_s=config.disturb_start_s,
            duration_s=config.push_duration_s,
            pause_s=config.push_pause_s,
            distance_m=config.push_distance_m,
            angle_deg=config.push_angle_deg,
            severity=config.severity,
        )
        self.pushes = tuple(
            Push(s.name, start + i * step_ns, start + i * step_ns + dur_ns, s.size)
            for i, s in enumerate(steps)
        )

    @property
    def end_ns(self) -> int:
        """When the last push is over (the origin when there are none)."""
        return self.pushes[-1].end_ns if self.pushes else self.origin_ns

    def active(self, now_ns: int) -> Push | None:
        for push in self.pushes:
            if push.start_ns <= now_ns < push.end_ns:
                return push
        return None

    def phase(self, now_ns: int) -> str:
        push = self.active(now_ns)
        return push.phase if push else ""

    def wrench(self, now_ns: int, state: VehicleState) -> Wrench:
        """The pole's body-frame wrench on the vehicle at ``now_ns`` (NED: fz + pushes down)."""
        push = self.active(now_ns)
        if push is None:
            self._anchor = None
            return Wrench()
        if self._anchor is None or self._anchor[0] != push.start_ns:
            self._anchor = (push.start_ns, state)
        a = self._anchor[1]
        duration = (push.end_ns - push.start_ns) / 1e9
        frac = (now_ns - push.start_ns) / (push.end_ns - push.start_ns)
        tip = push.displacement * 0.5 * (1.0 - math.cos(math.pi * frac))
        tip_rate = push.displacement * 0.5 * math.pi / duration * math.sin(math.pi * frac)
        cy, sy = math.cos(state.yaw), math.sin(state.yaw)
        vx, vy = cy * state.u - sy * state.v, sy * state.u + cy * state.v  # pool frame
        axis = push.axis
        if axis == "yaw":
            pos, vel = wrap_pi(state.yaw - a.yaw), state.r
        elif axis == "heave":
            pos, vel = a.z - state.z, -state.w  # up positive
        else:
            ay = a.yaw if axis == "surge" else a.yaw + math.pi / 2.0
            dx, dy = math.cos(ay), math.sin(ay)
            pos = (state.x - a.x) * dx + (state.y - a.y) * dy
            vel = vx * dx + vy * dy
        contact = self._contacts[axis]
        force = contact.k * (tip - pos) + contact.c * (tip_rate - vel)
        force = min(max(force, -contact.cap), contact.cap)  # a person only pushes so hard
        if axis == "yaw":
            return Wrench(mz=force)
        if axis == "heave":
            return Wrench(fz=-force)
        # the pool-frame force along (dx, dy), in the body frame
        return Wrench(fx=force * (dx * cy + dy * sy), fy=force * (-dx * sy + dy * cy))
