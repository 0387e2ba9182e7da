"""The seven one-shot trackers of the paper behind one small interface, plus the oracle.

Every tracker comes from ``cv2.legacy`` (opencv-contrib): the legacy API returns
float boxes, while the new ``cv2.TrackerX`` API rounds them to whole pixels, and
Boosting, MedianFlow, MOSSE and TLD exist only there.

What the wrapper adds, from measured behaviour (docs/core.md has the figures):

- the box is validated before ``init`` (an initial box partly outside the frame
  crashes MIL with ``std::bad_alloc`` and asserts in TLD and Boosting);
- every ``ok=False`` from OpenCV comes with the box (0, 0, 0, 0): we return the
  last good box instead, so callers never steer on a zero box;
- MIL and TLD draw from C ``rand()`` as well as OpenCV's RNG, so two instances in a
  process give different boxes.  We seed both (libc ``srand`` through ctypes and
  ``cv2.setRNGSeed``) right before ``init`` and again before each ``update``
  (seed + update index), under one process-wide lock: they are then bit-identical
  across instances, processes and threads, whatever else runs between its calls;
- frames are BGR uint8; a grayscale frame is converted (legacy Boosting refuses
  one), and a frame of another size than at ``init`` is refused;
- legacy Boosting segfaults on its first update when the init box's width or height
  has a fraction of 0.5 or more: its init box is floored to whole pixels (as legacy KCF
  truncates its own inside OpenCV).

Parameters are read from and written to OpenCV through ``write``/``read`` of a
JSON ``FileStorage``: the Python bindings expose no legacy ``Params`` classes.
``Tracker.params`` is what OpenCV reports after the overrides (float32 values
read back), so it can be recorded and handed to a replay as it is.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import json
import math
import threading
from collections.abc import Callable
from typing import Any, NamedTuple

import cv2
import numpy as np

from lockctl.errors import LockctlError
from lockctl.geometry import Box
from lockctl.trackers.protocol import MAX_SEED, Tracker, as_bgr, validate_box

__all__ = [
    "ALL_TRACKERS",
    "TRACKER_NAMES",
    "FIXED_SCALE",
    "MAX_SEED",
    "OpenCVTracker",
    "Tracker",
    "TruthTracker",
    "as_bgr",
    "builtin_params",
    "check_seed",
    "tracker_info",
    "validate_box",
]

TRACKER_NAMES: tuple[str, ...] = ("boosting", "mil", "medianflow", "mosse", "tld", "kcf", "csrt")
ALL_TRACKERS: tuple[str, ...] = TRACKER_NAMES + ("truth",)
#: the fixed-window built-ins: their own box for the ROI is the deviation reference
#: (lockctl.core.lock_core; a plugin says it with its ``fixed_scale`` attribute)
FIXED_SCALE = frozenset({"mosse", "kcf", "mil", "boosting"})

_FACTORIES: dict[str, str] = {
    "boosting": "TrackerBoosting_create",
    "mil": "TrackerMIL_create",
    "medianflow": "TrackerMedianFlow_create",
    "mosse": "TrackerMOSSE_create",
    "tld": "TrackerTLD_create",
    "kcf": "TrackerKCF_create",
    "csrt": "TrackerCSRT_create",
}

#: trackers that draw from C rand() and need the libc seed: MIL (measured: a second
#: instance in a process gave other boxes) and TLD (its fern classifiers are drawn with
#: rand() at init, tldEnsembleClassifier.cpp; measured the same way on simulator frames)
_LIBC_RAND_TRACKERS = frozenset({"mil", "tld"})
#: trackers whose init box must be whole pixels: legacy Boosting segfaults in its first
#: update when the box width or height has a fraction >= 0.5 (measured, OpenCV 5.1)
_WHOLE_PIXEL_INIT = frozenset({"boosting"})

#: trackers whose legacy wrapper raises "Can't update legacy tracker wrapper" in read()
#: (measured, OpenCV 5.1: MIL), so no parameter can be set on them
_NO_READ_TRACKERS = frozenset({"mil"})

# libc rand() is process-global: one lock serialises every seeded tracker call.
_RAND_LOCK = threading.Lock()
_libc: Any = None


class TrackerInfo(NamedTuple):
    name: str
    factory: str  # e.g. "cv2.legacy.TrackerCSRT_create"
    available: bool
    params: dict[str, Any]
    reason: str = ""  # why it is not available


def _srand(seed: int) -> None:
    global _libc
    if _libc is None:
        _libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6")
    _libc.srand(ctypes.c_uint(seed & 0xFFFFFFFF))


def _factory(name: str) -> Callable[[], Any]:
    legacy = getattr(cv2, "legacy", None)
    fn = getattr(legacy, _FACTORIES[name], None) if legacy is not None else None
    if fn is None:
        msg = (
            f"tracker {name!r} needs cv2.legacy.{_FACTORIES[name]}, missing from this OpenCV "
            f"{cv2.__version__}: install opencv-contrib-python-headless (and not the plain build)"
        )
        raise LockctlError(msg)
    return fn  # type: ignore[no-any-return]


def _read_params(cv_tracker: Any) -> dict[str, Any]:
    fs = cv2.FileStorage(".json", cv2.FILE_STORAGE_WRITE | cv2.FILE_STORAGE_MEMORY)
    cv_tracker.write(fs)
    text = fs.releaseAndGetString()
    return dict(json.loads(text)) if text.strip() else {}


def _coerce(name: str, key: str, value: Any, default: Any) -> Any:
    """An override of the default's type (OpenCV's read() silently ignores wrong types)."""
    try:
        if isinstance(default, bool) or isinstance(default, int):
            if isinstance(value, float) and not value.is_integer():
                raise ValueError
            return int(value)
        if isinstance(default, float):
            out = float(value)
            if not math.isfinite(out):
                raise ValueError
            return out
        if isinstance(default, list):
            if not isinstance(value, list | tuple) or len(value) != len(default):
                raise ValueError
            return [type(d)(v) for d, v in zip(default, value, strict=True)]
        if isinstance(default, str):
            if not isinstance(value, str):
                raise ValueError
            return value
    except (TypeError, ValueError):
        pass
    else:
        return value
    msg = f"tracker {name}: parameter {key}={value!r} must be like {default!r}"
    raise LockctlError(msg)


def _same(value: Any, other: Any) -> bool:
    """Equal as OpenCV stores it: floats are float32 inside the trackers."""
    if isinstance(value, list | tuple) and isinstance(other, list | tuple):
        return len(value) == len(other) and all(map(_same, value, other))
    if isinstance(value, float) or isinstance(other, float):
        if isinstance(other, str) or isinstance(value, str) or other is None:
            return False
        return bool(np.float32(value) == np.float32(other))
    return bool(value == other)


def builtin_params(name: str) -> dict[str, Any]:
    """OpenCV's default parameters of a built-in (empty for MOSSE and TLD: none exposed)."""
    return _read_params(_factory(name)())


def tracker_info() -> list[TrackerInfo]:
    """The seven trackers: factory, availability and default parameters."""
    out = []
    for name in TRACKER_NAMES:
        factory = f"cv2.legacy.{_FACTORIES[name]}"
        try:
            out.append(TrackerInfo(name, factory, True, builtin_params(name)))
        except (LockctlError, cv2.error) as exc:
            out.append(TrackerInfo(name, factory, False, {}, str(exc).splitlines()[0]))
    return out


class OpenCVTracker:
    """A cv2.legacy tracker through the tracker protocol (lockctl.trackers.protocol); a fresh
    OpenCV object at each init (they cannot re-init).  The host checks frames and boxes."""

    fixed_scale: bool

    def __init__(self, name: str, params: dict[str, Any] | None = None, seed: int = 0) -> None:
        self.name = name
        self.version = str(cv2.__version__)
        self.fixed_scale = name in FIXED_SCALE
        self._updates = 0
        self.factory = f"cv2.legacy.{_FACTORIES[name]}"
        self._create = _factory(name)
        self._seed = int(seed)
        defaults = _read_params(self._create())
        overrides = dict(params or {})
        unknown = sorted(set(overrides) - set(defaults))
        if unknown:
            known = ", ".join(defaults) or "none"
            msg = f"tracker {name}: unknown parameter(s) {', '.join(unknown)} (known: {known})"
            raise LockctlError(msg)
        coerced = {k: _coerce(name, k, v, defaults[k]) for k, v in overrides.items()}
        # a value equal to OpenCV's default needs no read(): a replay hands the recorded
        # params back as they are, and legacy MIL cannot read any (see _new)
        self._overrides = {k: v for k, v in coerced.items() if not _same(v, defaults[k])}
        self._params = _read_params(self._new())
        # OpenCV's read() skips some keys and clamps others (Boosting samplerSearchFactor,
        # KCF's 0/1 flags): a value that did not take would be recorded as used, but isn't
        ignored = [k for k, v in self._overrides.items() if not _same(v, self._params.get(k))]
        if ignored:
            said = ", ".join(
                f"{k}={self._overrides[k]!r} (reads back {self._params.get(k)!r})" for k in ignored
            )
            msg = f"tracker {name}: OpenCV did not take parameter(s) {said}"
            raise LockctlError(msg)
        self._cv: Any = None

    def _new(self) -> Any:
        cv_tracker = self._create()
        if self._overrides:
            if self.name in _NO_READ_TRACKERS:
                said = ", ".join(f"{k}={v!r}" for k, v in self._overrides.items())
                msg = (
                    f"tracker {self.name}: OpenCV's legacy {self.name.upper()} cannot take "
                    f"parameters (its read() is not implemented); only its defaults work, "
                    f"not {said}"
                )
                raise LockctlError(msg)
            current = _read_params(cv_tracker)
            current.update(self._overrides)
            fs = cv2.FileStorage(
                json.dumps(current), cv2.FILE_STORAGE_READ | cv2.FILE_STORAGE_MEMORY
            )
            try:
                cv_tracker.read(fs.root())
            except cv2.error as exc:  # e.g. CSRT asserts number_of_scales is odd
                said = ", ".join(f"{k}={v!r}" for k, v in self._overrides.items())
                reason = " ".join(str(exc.err).split())
                msg = f"tracker {self.name}: OpenCV refused the parameters {said}: {reason}"
                raise LockctlError(msg) from None
        return cv_tracker

    @property
    def params(self) -> dict[str, Any]:
        return dict(self._params)

    @property
    def seeds(self) -> dict[str, int]:
        if self.name in _LIBC_RAND_TRACKERS:
            return {"srand": self._seed, "cv2_rng": self._seed}
        return {"cv2_rng": self._seed}

    def _seeded(self, offset: int, call: Callable[[], Any]) -> Any:
        # cv2.setRNGSeed is per thread, srand per process: both set inside the lock,
        # right before the call, so nothing can draw between seeding and use.
        with _RAND_LOCK:
            if self.name in _LIBC_RAND_TRACKERS:
                _srand(self._seed + offset)
            cv2.setRNGSeed(self._seed + offset)
            return call()

    def seed(self, n: int) -> None:
        """The protocol's seed: set before init (cv2 RNG, and libc rand for MIL and TLD)."""
        self._seed = int(n)

    def init(self, frame: np.ndarray, box: Box) -> None:
        self._cv = self._new()
        self._updates = 0
        if self.name in _WHOLE_PIXEL_INIT:
            # floor keeps the box inside the frame and at least the 2 px validated above
            box = Box(*(float(math.floor(v)) for v in box))
        try:
            ok = self._seeded(0, lambda: self._cv.init(frame, tuple(box)))
        except cv2.error as exc:
            msg = f"tracker {self.name}: OpenCV refused the box {tuple(box)}: {exc.err}"
            raise LockctlError(msg) from None
        if ok is False:
            msg = f"tracker {self.name}: OpenCV could not initialise on box {tuple(box)}"
            raise LockctlError(msg)

    def update(self, frame: np.ndarray) -> tuple[bool, Box | None]:
        self._updates += 1
        try:
            ok, raw = self._seeded(self._updates, lambda: self._cv.update(frame))
        except cv2.error:
            return False, None  # an OpenCV assertion mid-track is a failed frame
        if not ok:
            return False, None
        box = Box(*(float(v) for v in raw))
        # OpenCV's own non-finite box is a plain tracker failure (not a malformed plugin)
        return (True, box) if all(math.isfinite(v) for v in box) else (False, None)


class TruthTracker:
    """The simulator's oracle: the true projected target box, for baselines and tests."""

    name = "truth"
    factory = "simulator ground truth"

    def __init__(self, truth: Callable[[], Box | None]) -> None:
        self._truth = truth

    def init(self, frame: np.ndarray, box: Box) -> None:
        return None

    def update(self, frame: np.ndarray) -> tuple[bool, Box | None]:
        box = self._truth()
        if box is None:
            return False, None
        box = Box(*(float(v) for v in box))
        return (box.is_valid(), box)


def builtin_factory(name: str) -> Callable[..., OpenCVTracker]:
    """The protocol's factory of a built-in: ``factory(**params) -> OpenCVTracker``."""

    def factory(**params: Any) -> OpenCVTracker:
        return OpenCVTracker(name, params or None)

    factory.name = name  # type: ignore[attr-defined]
    return factory


def check_seed(seed: Any, what: str) -> int:
    """``seed`` when it is a whole number OpenCV can take (0..MAX_SEED), else one line."""
    if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed <= MAX_SEED:
        msg = f"{what} {seed!r} must be a whole number from 0 to {MAX_SEED} (OpenCV's C int)"
        raise LockctlError(msg)
    return seed
