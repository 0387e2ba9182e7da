"""Plugin trackers that misbehave on purpose (module:attribute factories for the tests).

Each holds the init box for its first ``good`` updates (a real, if lazy, tracker: the
simulator's target hardly moves in a second), then does what its name says.
"""

from __future__ import annotations

import math
import time
from typing import Any


class Holding:
    """Holds the init box for its first ``good`` updates, then ``bad()``: the base of the
    test plugins here and in hostile_updates.py (a lazy but real tracker: the simulator's
    target hardly moves in a second)."""

    good = 2

    def __init__(self, **params: Any) -> None:
        self.params = dict(params)
        self.n = 0
        self.box = (0.0, 0.0, 0.0, 0.0)

    def init(self, frame: Any, box: tuple[float, float, float, float]) -> None:
        self.box = tuple(float(v) for v in box)  # type: ignore[assignment]
        self.n = 0

    def update(self, frame: Any) -> Any:
        self.n += 1
        return (True, self.box) if self.n <= self.good else self.bad()

    def bad(self) -> Any:
        return True, self.box


class Raising(Holding):
    name = "raiser"

    def bad(self) -> Any:
        msg = "the plugin's own bug"
        raise ZeroDivisionError(msg)


class NaNBox(Holding):
    name = "nanbox"

    def bad(self) -> Any:
        return True, (math.nan, 1.0, 2.0, 3.0)


class NegativeBox(Holding):
    name = "negbox"

    def bad(self) -> Any:
        x, y, w, h = self.box
        return True, (x, y, -w, h)


class WrongType(Holding):
    name = "wrongtype"

    def bad(self) -> Any:
        return "ok", "the box"


class InitRaises(Holding):
    name = "initraises"

    def init(self, frame: Any, box: tuple[float, float, float, float]) -> None:
        msg = "no model file"
        raise FileNotFoundError(msg)


class Slow(Holding):
    """Always right, but 60 ms an update: slower than the 33 ms frame period."""

    name = "slow"
    good = 10**9

    def update(self, frame: Any) -> Any:
        time.sleep(0.06)
        return super().update(frame)


class Seeded(Holding):
    """Records the seed it was given (the protocol's optional seed(n))."""

    name = "seeded"

    def seed(self, n: int) -> None:
        self.seeded = n


class RaisesAtOnce(Raising):
    """Raises on its first update: a lock under any load reaches it."""

    name = "raisesnow"
    good = 0
