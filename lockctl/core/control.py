"""Four PI loops from the deviations to MANUAL_CONTROL x, y, z, r, with the signs.

MANUAL_CONTROL as ArduSub reads it: x forward (+) / back, y right (+) / left,
r yaw clockwise (+) / anticlockwise, each -1000..1000 with 0 neutral; z throttle
0..1000 with 500 neutral, above 500 rises, below dives.

The mapping (deviations as in lockctl.core.deviation: reference minus current):

=====  ==========  ===========================================  ==================
axis   deviation   when the deviation is positive ...           the command
=====  ==========  ===========================================  ==================
x      dS          target looks smaller: we drifted back         forward, x > 0
y      dX          target drifted left in the image              move left, y < 0
z      dY          target drifted up in the image (we sank)      rise, z > 500
r      dYaw        we turned clockwise since the lock            turn back, r < 0
=====  ==========  ===========================================  ==================

So x = +PI(dS), y = -PI(dX), z = 500 + PI(dY), r = -PI(dYaw).  Gains are all
non-negative (the signs live here) and per second.  The closed-loop tests in
tests/core/test_closed_loop.py converge only with these signs.
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any, NamedTuple

from lockctl.core.deviation import Deviation
from lockctl.core.pid import PI
from lockctl.errors import LockctlError
from recorder.files import read_json

AXES: tuple[str, ...] = ("x", "y", "z", "r")
#: +1 or -1: command = SIGN * PI(deviation) (z around 500)
SIGNS: dict[str, int] = {"x": +1, "y": -1, "z": +1, "r": -1}
Z_NEUTRAL = 500


class ManualControl(NamedTuple):
    x: int
    y: int
    z: int
    r: int


NEUTRAL = ManualControl(0, 0, Z_NEUTRAL, 0)


@dataclass(frozen=True)
class AxisGains:
    kp: float
    ki: float

    def __post_init__(self) -> None:
        for name in ("kp", "ki"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
                msg = f"gain {name}={v!r} must be a finite number"
                raise LockctlError(msg)
            if v < 0:
                msg = f"gain {name}={v!r} must be >= 0 (the axis signs are fixed in control)"
                raise LockctlError(msg)


@dataclass(frozen=True)
class Gains:
    """PI gains per MANUAL_CONTROL axis: x surge <- dS, y sway <- dX, z heave <- dY,
    r yaw <- dYaw.  kp in command units per pixel (per radian for r), ki the same per
    second."""

    x: AxisGains
    y: AxisGains
    z: AxisGains
    r: AxisGains

    def to_dict(self) -> dict[str, dict[str, float]]:
        return {a: {k: float(v) for k, v in asdict(getattr(self, a)).items()} for a in AXES}

    @classmethod
    def from_dict(cls, data: Any) -> Gains:
        if not isinstance(data, dict) or set(data) != set(AXES):
            msg = "gains must be an object with exactly the axes x, y, z, r"
            raise LockctlError(msg)
        axes = {}
        for a in AXES:
            g = data[a]
            if not isinstance(g, dict) or set(g) != {"kp", "ki"}:
                msg = f"gains.{a} must be an object with exactly kp and ki"
                raise LockctlError(msg)
            axes[a] = AxisGains(g["kp"], g["ki"])
        return cls(**axes)

    def to_json(self) -> str:
        return json.dumps(self.to_dict(), indent=2) + "\n"

    @classmethod
    def load(cls, path: str | Path) -> Gains:
        return cls.from_dict(read_json(Path(path), "gains file", LockctlError))

    def save(self, path: str | Path) -> None:
        try:
            Path(path).write_text(self.to_json(), encoding="utf-8")
        except OSError as exc:
            msg = f"cannot write gains file {path}: {exc.strerror or exc}"
            raise LockctlError(msg) from None


# Starting values for a BlueROV2 at 640x480 with a ~120 px target, to tune live:
# x: a 40 px size error (target ~1/3 smaller) -> 160 forward; y, z: 100 px off centre
# -> 250; r: 0.5 rad (~30 deg) -> 300.  Integral gains ~1/8 of kp per second remove
# the steady offset of buoyancy and tether drag within a few seconds.
DEFAULT_GAINS = Gains(
    x=AxisGains(4.0, 0.5),
    y=AxisGains(2.5, 0.3),
    z=AxisGains(2.5, 0.3),
    r=AxisGains(600.0, 60.0),
)

DEFAULT_LIMIT = 600.0  # of 1000: keeps an automatic lock from driving at full thrust


class ControlOutput(NamedTuple):
    command: ManualControl
    p: tuple[float, float, float, float]  # P term per axis x, y, z, r (signed as sent)
    i: tuple[float, float, float, float]  # I term per axis, signed as sent
    saturated: tuple[bool, bool, bool, bool]


class Controller:
    """The four loops.  ``limit`` caps |x|, |y|, |r| and |z - 500| (z at most 500)."""

    def __init__(
        self,
        gains: Gains = DEFAULT_GAINS,
        *,
        limit: float = DEFAULT_LIMIT,
        integral_limit: float | None = None,
    ) -> None:
        if isinstance(limit, bool) or not isinstance(limit, int | float):
            msg = f"output limit {limit!r} must be a number"
            raise LockctlError(msg)
        if not 0 < limit <= 1000:
            msg = f"output limit {limit} must be in (0, 1000]"
            raise LockctlError(msg)
        self.limit = float(limit)
        self.gains = gains
        lims = {a: (min(self.limit, 500.0) if a == "z" else self.limit) for a in AXES}
        self.loops = {
            a: PI(
                getattr(gains, a).kp,
                getattr(gains, a).ki,
                output_limit=lims[a],
                integral_limit=None if integral_limit is None else min(integral_limit, lims[a]),
            )
            for a in AXES
        }

    def reset(self) -> None:
        for loop in self.loops.values():
            loop.reset()

    def set_gains(self, gains: Gains) -> None:
        for a in AXES:
            self.loops[a].set_gains(getattr(gains, a).kp, getattr(gains, a).ki)
        self.gains = gains

    def update(self, dev: Deviation, dt: float) -> ControlOutput:
        errors = {"x": dev.ds, "y": dev.dx, "z": dev.dy, "r": dev.dyaw}
        out = {a: SIGNS[a] * self.loops[a].update(errors[a], dt) for a in AXES}
        cmd = ManualControl(
            x=_round(out["x"]),
            y=_round(out["y"]),
            z=Z_NEUTRAL + _round(out["z"]),
            r=_round(out["r"]),
        )
        return ControlOutput(
            command=cmd,
            p=tuple(SIGNS[a] * self.loops[a].p for a in AXES),  # type: ignore[arg-type]
            i=tuple(SIGNS[a] * self.loops[a].i for a in AXES),  # type: ignore[arg-type]
            saturated=tuple(self.loops[a].saturated for a in AXES),  # type: ignore[arg-type]
        )

    def settings(self) -> dict[str, Any]:
        """What the session metadata records under "control"."""
        return {
            "limit": self.limit,
            "integral_limit": {a: self.loops[a].integral_limit for a in AXES},
            "signs": dict(SIGNS),
        }


def _round(v: float) -> int:
    # round half away from zero, so +-x stay symmetric (Python's round is to even)
    return int(math.copysign(math.floor(abs(v) + 0.5), v))
