"""Boxes in camera pixels: the one box type shared by trackers, control and records."""

from __future__ import annotations

import math
from typing import NamedTuple


class Box(NamedTuple):
    """An axis-aligned box (x, y) top-left, width and height, float camera pixels."""

    x: float
    y: float
    w: float
    h: float

    @property
    def cx(self) -> float:
        return self.x + self.w / 2.0

    @property
    def cy(self) -> float:
        return self.y + self.h / 2.0

    @property
    def area(self) -> float:
        return max(self.w, 0.0) * max(self.h, 0.0)

    def is_valid(self) -> bool:
        """Finite with strictly positive size."""
        return all(math.isfinite(v) for v in self) and self.w > 0 and self.h > 0

    def inside(self, width: int, height: int) -> bool:
        """Wholly inside a width x height frame."""
        return (
            self.x >= 0 and self.y >= 0 and self.x + self.w <= width and self.y + self.h <= height
        )

    def iou(self, other: Box) -> float:
        ix = max(0.0, min(self.x + self.w, other.x + other.w) - max(self.x, other.x))
        iy = max(0.0, min(self.y + self.h, other.y + other.h) - max(self.y, other.y))
        inter = ix * iy
        union = self.area + other.area - inter
        return inter / union if union > 0 else 0.0

    def scaled(self, sx: float, sy: float) -> Box:
        return Box(self.x * sx, self.y * sy, self.w * sx, self.h * sy)

    @classmethod
    def parse(cls, text: str) -> Box:
        """Parse 'x,y,w,h'; raise ValueError with a one-line reason."""
        parts = text.split(",")
        if len(parts) != 4:
            msg = f"box {text!r} must be x,y,w,h"
            raise ValueError(msg)
        try:
            box = cls(*(float(p) for p in parts))
        except ValueError:
            msg = f"box {text!r} must be four numbers x,y,w,h"
            raise ValueError(msg) from None
        if not box.is_valid():
            msg = f"box {text!r} must have a positive width and height"
            raise ValueError(msg)
        return box
