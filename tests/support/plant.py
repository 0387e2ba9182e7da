"""A simple vehicle-and-camera plant for the closed-loop sign tests.

A vehicle at (n, e, d) (NED, metres) with yaw psi (clockwise from north) looks along
its body x axis through a pinhole camera at a square target of side ``size`` metres.
MANUAL_CONTROL drives body velocities through a first-order lag (``tau``): x forward,
y right, z above 500 rises, r turns clockwise, each at full scale ``speed`` m/s
(``yaw_rate`` rad/s).  The box is the target's projection: the same geometry the
real camera gives, so a wrong sign in the controller drives the deviation away.
"""

from __future__ import annotations

import math

from lockctl.core.control import ManualControl
from lockctl.geometry import Box


class Plant:
    def __init__(
        self,
        *,
        target: tuple[float, float, float] = (2.0, 0.0, 0.0),
        size: float = 0.3,
        focal_px: float = 500.0,
        width: int = 640,
        height: int = 480,
        speed: float = 1.0,
        yaw_rate: float = 1.5,
        tau: float = 0.3,
    ) -> None:
        self.target, self.size, self.focal = target, size, focal_px
        self.width, self.height = width, height
        self.speed, self.yaw_rate, self.tau = speed, yaw_rate, tau
        self.n = self.e = self.d = self.psi = 0.0
        self.v = [0.0, 0.0, 0.0, 0.0]  # body surge, sway, heave (down), yaw rate
        # a steady disturbance (current, buoyancy) per body axis, m/s or rad/s: only
        # the integral terms can cancel it
        self.drift = [0.0, 0.0, 0.0, 0.0]

    def box(self) -> Box | None:
        """The target's box, None when it is behind the camera."""
        rn, re, rd = (t - p for t, p in zip(self.target, (self.n, self.e, self.d), strict=True))
        fwd = math.cos(self.psi) * rn + math.sin(self.psi) * re
        right = -math.sin(self.psi) * rn + math.cos(self.psi) * re
        if fwd < 0.2:
            return None
        u = self.width / 2 + self.focal * right / fwd
        v = self.height / 2 + self.focal * rd / fwd
        s = self.focal * self.size / fwd
        return Box(u - s / 2, v - s / 2, s, s)

    def step(self, cmd: ManualControl, dt: float) -> None:
        goal = [
            self.speed * cmd.x / 1000.0,
            self.speed * cmd.y / 1000.0,
            -self.speed * (cmd.z - 500) / 500.0,
            self.yaw_rate * cmd.r / 1000.0,
        ]
        a = dt / (self.tau + dt)
        self.v = [v + a * (g - v) for v, g in zip(self.v, goal, strict=True)]
        vx, vy, vz, vr = (v + w for v, w in zip(self.v, self.drift, strict=True))
        c, s = math.cos(self.psi), math.sin(self.psi)
        self.n += (c * vx - s * vy) * dt
        self.e += (s * vx + c * vy) * dt
        self.d += vz * dt
        self.psi += vr * dt
