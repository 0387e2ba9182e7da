"""Deviations of the tracked box from the reference box, the paper's typo fixed.

With the reference box (x_u, y_u, w_u, h_u) drawn by the operator and the current
box (x_k, y_k, w_k, h_k):

    dX   = (x_u + w_u/2) - (x_k + w_k/2)      centre, pixels (the paper prints (x+w)/2)
    dY   = (y_u + h_u/2) - (y_k + h_k/2)      centre, pixels, image y grows downwards
    dS   = (w_u - w_k)/2 + (h_u - h_k)/2      size, pixels (> 0: target looks smaller)
    dYaw = wrap(yaw_k - yaw_u)                radians in [-pi, pi)

So dX > 0 when the target drifted left in the image, dY > 0 when it drifted up,
dS > 0 when it got smaller (further away), dYaw > 0 when the vehicle turned
clockwise (NED yaw) since the lock started.  lockctl.core.control maps these to thrust.
"""

from __future__ import annotations

import math
from typing import NamedTuple

from lockctl.errors import LockctlError
from lockctl.geometry import Box

TWO_PI = 2.0 * math.pi


class Deviation(NamedTuple):
    dx: float
    dy: float
    ds: float
    dyaw: float

    @property
    def position_error(self) -> float:
        """sqrt(dX^2 + dY^2): rovlock's reading of the paper's "position error"."""
        return math.hypot(self.dx, self.dy)


def wrap_pi(angle: float) -> float:
    """``angle`` wrapped to [-pi, pi); 3*pi/2 -> -pi/2, pi -> -pi."""
    if not math.isfinite(angle):
        msg = f"angle {angle!r} must be finite"
        raise LockctlError(msg)
    out = math.fmod(angle + math.pi, TWO_PI)
    if out < 0:
        out += TWO_PI
    out -= math.pi
    # fmod can round up to exactly pi for inputs just below an odd multiple of pi
    return -math.pi if out >= math.pi else out


def compute_deviation(ref: Box, cur: Box, yaw: float, ref_yaw: float) -> Deviation:
    """The four deviations of ``cur`` from ``ref`` (boxes in the same pixels)."""
    for label, box in (("reference", ref), ("current", cur)):
        if not all(math.isfinite(v) for v in box):
            msg = f"{label} box {tuple(box)} must be finite"
            raise LockctlError(msg)
    ref, cur = Box(*ref), Box(*cur)
    dx = ref.cx - cur.cx
    dy = ref.cy - cur.cy
    ds = (ref.w - cur.w) / 2.0 + (ref.h - cur.h) / 2.0
    return Deviation(dx, dy, ds, wrap_pi(yaw - ref_yaw))
