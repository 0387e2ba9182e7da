"""Plugin trackers that misbehave outside ``update`` (module:attribute factories for the
tests of tests/plugins/test_plugin_faults.py): they print on stdout, hold NaN or an
infinity in their params, have seeds that are not whole numbers, a params that raises, or
are a plain function with an underscore in its name."""

from __future__ import annotations

import math
from typing import Any


class _Base:
    def __init__(self, **params: Any) -> None:
        self.params = dict(params)
        self.box = (0.0, 0.0, 0.0, 0.0)

    def init(self, frame: Any, box: tuple[float, float, float, float]) -> None:
        self.box = tuple(float(v) for v in box)  # type: ignore[assignment]

    def update(self, frame: Any) -> Any:
        return True, self.box


class Printer(_Base):
    name = "printer"

    def init(self, frame: Any, box: tuple[float, float, float, float]) -> None:
        print("PLUGIN SAYS HELLO FROM INIT", flush=True)
        super().init(frame, box)

    def update(self, frame: Any) -> Any:
        print("PLUGIN SAYS HELLO ON STDOUT", flush=True)
        return super().update(frame)


class NanParam(_Base):
    name = "nanparam"

    def __init__(self, **params: Any) -> None:
        super().__init__(**params)
        self.params = {"thr": math.nan, "scales": [1.0, math.inf]}


class BadSeeds(_Base):
    name = "badseeds"
    seeds = {"a": "not-an-int"}


class HugeSeed(_Base):
    name = "hugeseed"
    seeds = {"cv2_rng": 2**40}


class ParamsRaises(_Base):
    name = "paramsraises"

    def __init__(self, **params: Any) -> None:
        self.box = (0.0, 0.0, 0.0, 0.0)

    @property
    def params(self) -> dict[str, Any]:
        msg = "params property raises"
        raise RuntimeError(msg)


def make_tracker(**params: Any) -> _Base:
    """A factory function without a ``name``: the form rovlock's own hint gives."""
    return _Base(**params)
