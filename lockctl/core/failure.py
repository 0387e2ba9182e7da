"""Track-failure detection layered on top of the tracker's own flag.

The flag alone cannot be trusted (measured, see docs/core.md): Boosting and
MIL never report failure, TLD reports ok while its box shrinks to a fraction of
the target, MedianFlow and TLD report ok with a box past the frame edge.  So each
processed frame is checked, in this order, and the first reason wins:

``tracker``     the tracker said ok=False;
``degenerate``  the box is not finite or smaller than ``min_size_px`` on a side;
``outside``     less than ``min_inside`` of the box area lies inside the frame, or its
                centre is outside the frame;
``shrink``      the box's linear scale sqrt(area / reference area) fell below ``min_scale``;
``grow``        ... or rose above ``max_scale``;
``jump``        from the last good frame, the centre moved more than ``max_jump`` reference
                diagonals, or the linear scale changed by more than ``max_step_scale`` times.

Defaults, and why: a position lock holds the target near its reference box, so a
box at half or twice the reference size (``min_scale`` 0.5, ``max_scale`` 2.0)
means the vehicle has moved a long way forward/back or, far more often, the
tracker has latched onto part of the target or the background.  A target of
~120 px moving with the paper's 30 cm / 30 deg disturbances at 30 fps moves a few
pixels a frame; half its diagonal in one frame (``max_jump`` 0.5, ~85 px) is a
re-detection elsewhere, not motion.  Likewise a 1.5x size step between two
frames.  ``min_inside`` 0.5: a target may sit partly past the edge while the lock
pulls it back, but a box mostly outside the frame tracks nothing we can see.

The simulator's oracle (``tracker=ORACLE``, the projected true box) is checked without
the jump test: its box cannot be a re-detection, so a jump of it is true motion seen
at a low frame rate.  The measurement, and why the bound stays per processed frame for
the real trackers, are in docs/core.md.

The detector is not latching: the caller decides what a failure does (the engine
goes to ``lost`` and sends neutral).  A failed frame does not move the "last good"
box the jump test compares with.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields
from typing import Any

from lockctl.errors import LockctlError
from lockctl.geometry import Box

ORACLE = "truth"  # the simulator's oracle tracker (lockctl.core.tracking.TRUTH)
REASONS: tuple[str, ...] = ("tracker", "degenerate", "outside", "shrink", "grow", "jump")


@dataclass(frozen=True)
class FailureConfig:
    min_size_px: float = 4.0
    min_inside: float = 0.5
    min_scale: float = 0.5
    max_scale: float = 2.0
    max_jump: float = 0.5
    max_step_scale: float = 1.5

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if isinstance(value, bool) or not isinstance(value, int | float):
                msg = f"failure threshold {f.name}={value!r} must be a number"
                raise LockctlError(msg)
            if not math.isfinite(value) or value <= 0:
                msg = f"failure threshold {f.name}={value!r} must be finite and > 0"
                raise LockctlError(msg)
        if self.min_inside > 1:
            msg = f"failure threshold min_inside={self.min_inside} must be at most 1"
            raise LockctlError(msg)
        if not self.min_scale < 1 < self.max_scale:
            msg = f"failure thresholds need min_scale < 1 < max_scale, got {self.min_scale}, "
            msg += f"{self.max_scale}"
            raise LockctlError(msg)
        if self.max_step_scale <= 1:
            msg = f"failure threshold max_step_scale={self.max_step_scale} must be > 1"
            raise LockctlError(msg)

    def to_dict(self) -> dict[str, float]:
        return asdict(self)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> FailureConfig:
        names = {f.name for f in fields(cls)}
        unknown = sorted(set(data) - names)
        if unknown:
            msg = f"unknown failure threshold(s) {', '.join(unknown)} (known: {', '.join(names)})"
            raise LockctlError(msg)
        return cls(**data)


def _inside_fraction(box: Box, width: int, height: int) -> float:
    ix = max(0.0, min(box.x + box.w, float(width)) - max(box.x, 0.0))
    iy = max(0.0, min(box.y + box.h, float(height)) - max(box.y, 0.0))
    return (ix * iy) / box.area if box.area > 0 else 0.0


class FailureDetector:
    """Checks each tracked box against the reference box of the lock."""

    def __init__(
        self,
        frame_w: int,
        frame_h: int,
        config: FailureConfig | None = None,
        *,
        tracker: str = "",
    ) -> None:
        if frame_w <= 0 or frame_h <= 0:
            msg = f"frame size {frame_w}x{frame_h} must be positive"
            raise LockctlError(msg)
        self.frame_w = int(frame_w)
        self.frame_h = int(frame_h)
        self.config = config or FailureConfig()
        self.jump_test = tracker != ORACLE  # the tracker whose boxes are checked
        self._ref: Box | None = None
        self._last: Box | None = None

    @property
    def ref_box(self) -> Box | None:
        return self._ref

    def reset(self, ref_box: Box) -> None:
        """Start a lock on ``ref_box`` (the operator's box)."""
        ref = Box(*(float(v) for v in ref_box))
        if not ref.is_valid():
            msg = f"reference box {tuple(ref)} must be finite with a positive size"
            raise LockctlError(msg)
        self._ref = ref
        self._last = ref

    def check(self, tracker_ok: bool, box: Box) -> str:
        """ "" when the frame is fine, else the reason (one of ``REASONS``)."""
        if self._ref is None or self._last is None:
            msg = "FailureDetector.check() before reset(ref_box)"
            raise LockctlError(msg)
        reason = self._reason(bool(tracker_ok), Box(*(float(v) for v in box)))
        if not reason:
            self._last = Box(*(float(v) for v in box))
        return reason

    def _reason(self, tracker_ok: bool, box: Box) -> str:
        cfg, ref, last = self.config, self._ref, self._last
        assert ref is not None and last is not None
        if not tracker_ok:
            return "tracker"
        if not box.is_valid() or box.w < cfg.min_size_px or box.h < cfg.min_size_px:
            return "degenerate"
        if (
            not (0.0 <= box.cx <= self.frame_w and 0.0 <= box.cy <= self.frame_h)
            or _inside_fraction(box, self.frame_w, self.frame_h) < cfg.min_inside
        ):
            return "outside"
        scale = math.sqrt(box.area / ref.area)
        if scale < cfg.min_scale:
            return "shrink"
        if scale > cfg.max_scale:
            return "grow"
        if not self.jump_test:
            return ""
        diag = math.hypot(ref.w, ref.h)
        if math.hypot(box.cx - last.cx, box.cy - last.cy) > cfg.max_jump * diag:
            return "jump"
        step = math.sqrt(box.area / last.area)
        if step > cfg.max_step_scale or step < 1.0 / cfg.max_step_scale:
            return "jump"
        return ""
