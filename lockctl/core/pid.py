"""A PI controller for one axis: u = kp*e + ki*integral(e dt), limited, without windup.

The paper's law is u = Kp*d_k + Ki*sum(d_k); summing per frame makes the integral
gain depend on the frame rate (and on which frames a slow tracker processed), so
here the integral is scaled by the real time step ``dt`` (seconds) and ``ki`` is
per second.  Two guards against windup:

- conditional integration: while the output is saturated, error that would push it
  further into saturation is not integrated (error of the other sign still is, so
  the output leaves saturation as soon as the error turns);
- the I term itself is clamped to +-``integral_limit`` (default: the output limit).

``dt`` = 0 is allowed (P only, nothing integrated: e.g. the first frame of a lock);
a negative or non-finite ``dt`` or error is refused.
"""

from __future__ import annotations

import math

from lockctl.errors import LockctlError


def _finite(name: str, value: float) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        msg = f"{name} {value!r} must be a finite number"
        raise LockctlError(msg)
    return float(value)


class PI:
    """One PI loop.  ``p``, ``i`` are the terms of the last output, ``saturated`` its clamp."""

    def __init__(
        self,
        kp: float,
        ki: float,
        *,
        output_limit: float,
        integral_limit: float | None = None,
    ) -> None:
        self.output_limit = _finite("output_limit", output_limit)
        if self.output_limit <= 0:
            msg = f"output_limit {output_limit!r} must be > 0"
            raise LockctlError(msg)
        lim = self.output_limit if integral_limit is None else integral_limit
        self.integral_limit = _finite("integral_limit", lim)
        if self.integral_limit < 0:
            msg = f"integral_limit {integral_limit!r} must be >= 0"
            raise LockctlError(msg)
        self.kp = 0.0
        self.ki = 0.0
        self.set_gains(kp, ki)
        self.reset()

    def set_gains(self, kp: float, ki: float) -> None:
        """New gains; the I term is kept continuous (bumpless) by rescaling the integral."""
        kp, ki = _finite("kp", kp), _finite("ki", ki)
        if kp < 0 or ki < 0:
            msg = f"gains kp={kp}, ki={ki} must be >= 0 (signs belong to the axis mapping)"
            raise LockctlError(msg)
        integral = getattr(self, "integral", 0.0)
        if self.ki > 0 and ki > 0:
            integral = integral * self.ki / ki
        elif ki == 0:
            integral = 0.0
        self.kp, self.ki = kp, ki
        self.integral = integral

    def reset(self) -> None:
        self.integral = 0.0  # integral of the error, error-units * s
        self.p = 0.0
        self.i = 0.0
        self.output = 0.0
        self.saturated = False

    def update(self, error: float, dt: float) -> float:
        error = _finite("error", error)
        dt = _finite("dt", dt)
        if dt < 0:
            msg = f"dt {dt} must be >= 0 seconds"
            raise LockctlError(msg)
        lim = self.output_limit
        p = self.kp * error
        candidate = self.integral + error * dt
        raw = p + self.ki * candidate
        pushing_out = abs(raw) > lim and error * raw > 0
        if not pushing_out:
            self.integral = candidate
        i = self.ki * self.integral
        if abs(i) > self.integral_limit:
            i = math.copysign(self.integral_limit, i)
            self.integral = i / self.ki
        total = p + i
        self.saturated = abs(total) > lim
        self.p, self.i = p, i
        self.output = max(-lim, min(lim, total))
        return self.output
