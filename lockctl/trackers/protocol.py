"""The tracker protocol, and the host wrapper every tracker runs inside (built-in or plugin).

A tracker is made by a *factory*, ``factory(**params) -> tracker``; the tracker has
``init(frame_bgr, box) -> None`` (``box = (x, y, w, h)``, float pixels) and
``update(frame_bgr) -> (ok, box)``.  Optional: ``name`` (on the factory: lowercase letters
and digits, the tracker's part of the acquisition name), ``version``, ``params`` (a dict
that ``factory(**params)`` accepts again: it is recorded and handed back by replay),
``fixed_scale`` (True: the deviation reference is the tracker's own box on the lock frame,
as for the fixed-window built-ins) and ``seed(n)`` for randomised trackers.

The seven built-ins (``lockctl.trackers.opencv.OpenCVTracker``) and the simulator's oracle are
implemented through this protocol and run in the same :class:`Tracker` host as any plugin.
The host does what no tracker should have to: it checks the frame (BGR uint8, the size of
init) and the init box, keeps the last good box for every ``ok=False``, and *contains*
a tracker's faults, so that a plugin can never crash the engine, replay or the bench:

- an exception in ``update`` is a failed frame with ``failure = "exception"`` and the
  exception's one-line ``error``; in ``init`` (or the factory) a one-line LockctlError,
  so the lock is refused with the message;
- a result that is not ``(bool, 4 finite numbers with w, h >= 0)`` is a failed frame with
  ``failure = "malformed"`` and what was wrong in ``error``;
- an update past its deadline is a failed frame with ``failure = "timeout"``.

A plugin (anything but the built-ins and ``truth``) runs in this host inside a worker
process of its own (``lockctl.trackers.isolation``), so that also ``SystemExit``,
``KeyboardInterrupt``, an update that never returns and ``os._exit`` are contained.

Callers take ``tracker.failure`` as the frame's failure reason before the failure
detector's own tests (``lockctl.core.lock_core.LockCore``, replay, the bench).
"""

from __future__ import annotations

import math
import numbers
from typing import Any, Protocol, runtime_checkable

import cv2
import numpy as np

from lockctl.errors import LockctlError
from lockctl.geometry import Box

Box4 = tuple[float, float, float, float]
#: the failure reasons of a tracker's own faults (beside lockctl.core.failure.REASONS)
EXCEPTION = "exception"
MALFORMED = "malformed"
TIMEOUT = "timeout"  # the update did not end by its deadline (lockctl.trackers.isolation)
PLUGIN_REASONS = (EXCEPTION, MALFORMED, TIMEOUT)
#: the largest seed: OpenCV's cv2.setRNGSeed and libc srand take a C int
MAX_SEED = 2**31 - 1


class UnrecordableError(LockctlError):
    """A tracker's params or seeds that cannot be recorded (NaN or an infinity, a seed
    OpenCV cannot take, a property that raises): bad input, refused before anything is
    recorded, wherever the tracker runs (a plugin's worker process says it as such)."""


@runtime_checkable
class TrackerProtocol(Protocol):
    """What rovlock calls on a tracker (the optional attributes are read with getattr)."""

    def init(self, frame_bgr: np.ndarray, box: Box4) -> None: ...

    def update(self, frame_bgr: np.ndarray) -> tuple[bool, Box4 | None]: ...


class TrackerFactory(Protocol):
    """``factory(**params) -> tracker``: a class, a function or a functools.partial."""

    def __call__(self, **params: Any) -> TrackerProtocol: ...


def one_line(exc: BaseException) -> str:
    """``Type: first line of the message``: what a contained fault records."""
    text = " ".join(str(exc).split()) if str(exc).strip() else ""
    return f"{type(exc).__name__}: {text}" if text else type(exc).__name__


def as_bgr(frame: Any) -> np.ndarray:
    """Check a frame and return it as contiguous BGR uint8 (grayscale is converted)."""
    if not isinstance(frame, np.ndarray) or frame.dtype != np.uint8:
        msg = "frame must be a numpy uint8 image"
        raise LockctlError(msg)
    if frame.ndim == 2:
        frame = cv2.cvtColor(frame, cv2.COLOR_GRAY2BGR)
    elif frame.ndim != 3 or frame.shape[2] != 3:
        msg = f"frame must be H x W x 3 BGR (or H x W gray), got shape {frame.shape}"
        raise LockctlError(msg)
    if frame.shape[0] < 8 or frame.shape[1] < 8:
        msg = f"frame of {frame.shape[1]}x{frame.shape[0]} is too small to track in"
        raise LockctlError(msg)
    return np.ascontiguousarray(frame)


def validate_box(box: Box, width: int, height: int) -> Box:
    """The init box as floats, or a LockctlError saying what is wrong with it."""
    try:
        box = Box(*(float(v) for v in box))
    except (TypeError, ValueError):
        msg = f"box {box!r} must be four numbers x, y, w, h"
        raise LockctlError(msg) from None
    if not box.is_valid():
        msg = f"box {tuple(box)} must be finite with a positive width and height"
        raise LockctlError(msg)
    if box.w < 2 or box.h < 2:
        msg = f"box {tuple(box)} is smaller than 2x2 pixels"
        raise LockctlError(msg)
    if not box.inside(width, height):
        msg = f"box {tuple(box)} is not wholly inside the {width}x{height} frame"
        raise LockctlError(msg)
    return box


def check_result(result: Any) -> tuple[bool, Box | None, str]:
    """(ok, box, "") for a well-formed ``update`` result, else (False, None, what is wrong).
    A box is only looked at when ok is True (an ``ok=False`` may come with anything)."""
    try:
        ok, raw = result
    except (TypeError, ValueError):
        return False, None, f"update returned {type(result).__name__}, not (ok, box)"
    if not isinstance(ok, bool | np.bool_):
        return False, None, f"ok is {type(ok).__name__}, not bool"
    if not ok:
        return False, None, ""
    if isinstance(raw, str | bytes) or not hasattr(raw, "__len__") or len(raw) != 4:
        return False, None, f"box {raw!r:.60} is not four numbers x, y, w, h"
    vals = list(raw)
    if any(isinstance(v, bool | np.bool_) or not isinstance(v, numbers.Real) for v in vals):
        return False, None, f"box {raw!r:.60} is not four numbers x, y, w, h"
    box = Box(*(float(v) for v in vals))
    if not all(math.isfinite(v) for v in box):
        return False, None, f"box {tuple(box)} is not finite"
    if box.w < 0 or box.h < 0:
        return False, None, f"box {tuple(box)} has a negative size"
    return True, box, ""


class Tracker:
    """One tracker in its host: ``init`` on the operator's box, then ``update`` per frame.

    ``name`` is the acquisition-name part, ``spec`` what resolves it again (a built-in
    name, an entry point's name or ``module:attribute``), ``source`` the
    ``lockctl.trackers.registry.TrackerSource`` it came from (None for the oracle)."""

    def __init__(
        self,
        impl: Any,
        *,
        name: str,
        spec: str = "",
        source: Any = None,
        params: dict[str, Any] | None = None,
        seed: int | None = None,
    ) -> None:
        self.impl = impl
        self.name = name
        self.spec = spec or name
        self.source = source
        self._given = dict(params or {})
        self._seed = seed
        self.factory = str(getattr(impl, "factory", "") or self.spec)
        self._last: Box | None = None
        self._size: tuple[int, int] | None = None
        self.updates = 0
        self.failure = ""  # "" or a PLUGIN_REASONS entry for the last update
        self.error = ""  # the one-line message that goes with it

    @property
    def params(self) -> dict[str, Any]:
        own = getattr(self.impl, "params", None)
        return dict(own) if isinstance(own, dict) else dict(self._given)

    @property
    def seeds(self) -> dict[str, int]:
        own = getattr(self.impl, "seeds", None)
        if isinstance(own, dict):
            return {str(k): int(v) for k, v in own.items()}
        return {"seed": int(self._seed)} if self._seed is not None else {}

    def check_recordable(self) -> None:
        """Read ``params`` and ``seeds`` once, as the session metadata will: a property that
        raises, a seed that is not a whole number in 0..MAX_SEED or a NaN/infinite parameter
        is a one-line LockctlError now, before the tracker is used or anything recorded."""
        try:
            params = self.params
        except Exception as exc:  # noqa: BLE001 - a plugin's fault, said in one line
            msg = f"tracker {self.name}: its params raised {one_line(exc)}"
            raise UnrecordableError(msg) from None
        check_finite(params, f"tracker {self.name}")
        try:
            own = getattr(self.impl, "seeds", None)
        except Exception as exc:  # noqa: BLE001 - as for params
            msg = f"tracker {self.name}: its seeds raised {one_line(exc)}"
            raise UnrecordableError(msg) from None
        if own is None:
            return
        if not isinstance(own, dict):
            msg = f"tracker {self.name}: seeds is {type(own).__name__}, not a dict of name: int"
            raise UnrecordableError(msg)
        for key, value in own.items():
            if (
                isinstance(value, bool)
                or not isinstance(value, numbers.Integral)
                or not 0 <= int(value) <= MAX_SEED
            ):
                msg = (
                    f"tracker {self.name}: seed {key!r} is {value!r:.40}, not a whole "
                    f"number from 0 to {MAX_SEED}"
                )
                raise UnrecordableError(msg)

    @property
    def fixed_scale(self) -> bool | None:
        value = getattr(self.impl, "fixed_scale", None)
        return bool(value) if value is not None else None

    @property
    def last_box(self) -> Box | None:
        return self._last

    def init(self, frame_bgr: np.ndarray, box: Box) -> None:
        frame = as_bgr(frame_bgr)
        h, w = frame.shape[:2]
        box = validate_box(box, w, h)
        try:
            self.impl.init(frame, box)
        except LockctlError:
            raise
        except Exception as exc:  # noqa: BLE001 - a plugin's fault, said in one line
            msg = f"tracker {self.name}: init raised {one_line(exc)}"
            raise LockctlError(msg) from None
        self._size = (w, h)
        self._last = box
        self.updates = 0
        self.failure = self.error = ""

    def update(self, frame_bgr: np.ndarray) -> tuple[bool, Box]:
        """(ok, box): a float box; on ok=False the last good box (``failure`` says why
        when it was the tracker's own fault)."""
        if self._last is None or self._size is None:
            msg = f"tracker {self.name}: update() before init()"
            raise LockctlError(msg)
        frame = as_bgr(frame_bgr)
        if (frame.shape[1], frame.shape[0]) != self._size:
            msg = (
                f"tracker {self.name}: frame is {frame.shape[1]}x{frame.shape[0]}, "
                f"was {self._size[0]}x{self._size[1]} at init"
            )
            raise LockctlError(msg)
        self.failure = self.error = ""
        try:
            result = self.impl.update(frame)
        except Exception as exc:  # noqa: BLE001 - contained: a failed frame, never a crash
            self.updates += 1
            self.failure, self.error = EXCEPTION, one_line(exc)
            return False, self._last
        self.updates += 1
        ok, box, why = check_result(result)
        if why:
            self.failure, self.error = MALFORMED, why
            return False, self._last
        if ok and box is not None:
            self._last = box
            return True, box
        return False, self._last


def non_finite(value: Any, path: str = "") -> str:
    """The first key path in ``value`` (dicts, lists) whose number is NaN or infinite, or
    "" when there is none: JSON has no such numbers, so they cannot be recorded."""
    if isinstance(value, float | int) and not isinstance(value, bool):
        return "" if math.isfinite(value) else (path or "value")
    if hasattr(value, "item") and not isinstance(value, str | bytes | dict | list | tuple):
        try:  # numpy scalars
            return non_finite(value.item(), path)
        except (TypeError, ValueError):
            return ""
    if isinstance(value, dict):
        for k, v in value.items():
            if found := non_finite(v, f"{path}.{k}" if path else str(k)):
                return found
    elif isinstance(value, list | tuple):
        for i, v in enumerate(value):
            if found := non_finite(v, f"{path}[{i}]"):
                return found
    return ""


def check_finite(params: Any, where: str) -> None:
    """One-line LockctlError when ``params`` holds NaN or an infinity (see ``non_finite``)."""
    if found := non_finite(params):
        msg = (
            f"{where}: parameter {found} is not a finite number; NaN and infinity cannot "
            "be recorded (JSON has neither)"
        )
        raise UnrecordableError(msg)
