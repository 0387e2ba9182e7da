"""The tracker step, one rule for the live engine, replay and the bench.

A tracker works on the *working image*: the camera frame resized to the recorded working
size (``resize_for_tracker``; the simulator's oracle ``truth`` takes the
camera frame).  It is initialised there on the operator's box scaled by ``scale`` (working
pixels per camera pixel), and every box it reports is scaled back by ``1 / scale``, so
everything outside this module is in camera pixels.  ``TrackerRun`` is that: made and
initialised by ``TrackerRun.start``, stepped by ``TrackerRun.update``, which times the
update and takes the tracker's own fault (``lockctl.trackers.protocol``: exception,
malformed) as the failure before the caller's check (the live ``FailureDetector`` or
replay's ``FailureJudge``).

Every update has a deadline (``deadline_s``, default
``lockctl.trackers.isolation.DEADLINE_S``, recorded as the metadata's
``tracker.deadline_s``): an update that ends past it, on the monotonic clock whatever
``perf`` the caller times with, is the frame's failure ``timeout``.  A plugin runs in a
worker process (``lockctl.trackers.isolation``), which is killed at the deadline, so an
update that never returns ends there too; the built-ins run in process and are judged
when they return.

``start_lock`` is the lock: besides the run it gives the *deviation reference*, what dX,
dY, dS are taken against (``lockctl.core.lock_core`` explains why): for the fixed-window
trackers, the box a throwaway instance of the same tracker, seeded the same, reports
when initialised on the lock frame and updated once on it (``lock_reference``); the
operator's box for the others.  MOSSE fails from its very first update for some box
sizes; live, ``start_lock`` grows or shrinks the box a few pixels until it holds
(``probe_box``), and records that box as the ROI, so replay starts the recorded tracker
on it as it is, and probes as live for another tracker and at every re-init.
``LockCore`` (live, the bench's closed loop) and ``replay.runner`` (``--pace`` any)
call these and nothing else to init, update and scale.
"""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Callable
from typing import Any, NamedTuple

import cv2
import numpy as np

from lockctl.core.failure import ORACLE
from lockctl.errors import LockctlError
from lockctl.geometry import Box
from lockctl.trackers.factory import create_tracker
from lockctl.trackers.isolation import DEADLINE_S, IN_PROCESS, check_deadline, host_tracker
from lockctl.trackers.opencv import FIXED_SCALE
from lockctl.trackers.protocol import TIMEOUT, Tracker
from lockctl.trackers.registry import fixed_scale

RESIZE_METHOD = "INTER_AREA"  # recorded; replay resizes the same way


def resize_for_tracker(frame: np.ndarray, size: tuple[int, int] | None) -> np.ndarray:
    """Deterministic resize to the tracker's working size (w, h); None keeps the frame."""
    if size is None or (frame.shape[1], frame.shape[0]) == tuple(size):
        return frame
    return cv2.resize(frame, (int(size[0]), int(size[1])), interpolation=cv2.INTER_AREA)


#: trackers probed at lock start (fail from the first update for some sizes, see probe_box)
FIRST_UPDATE_PROBE = frozenset({"mosse"})
PROBE_STEPS = (0, 4, -4, 8, -8, 12, -12, 16, -16)  # px added to width and height
#: fixed-window trackers: their own box for the ROI is the deviation reference
TRACKER_REFERENCE = FIXED_SCALE  # and plugins with fixed_scale = True (tracker_registry)
#: where the deviation reference came from (the ``ref_source`` of lock_start)
REF_TRACKER = "tracker_on_lock_frame"
REF_ROI = "roi"
TRUTH = ORACLE

Check = Callable[[bool, Box], str]
Around = tuple[Callable[[], None], Callable[[], None]]


class TrackerStep(NamedTuple):
    """One update, in camera pixels."""

    tracker_ok: bool  # the tracker's own flag
    box: Box  # what it reported (on ok=False its last good box), camera pixels
    update_ns: int  # the update's own time (perf clock)
    failure: str  # "" or why this frame failed: the tracker's own fault, else the check's
    error: str  # the tracker's one-line message for its own fault ("" otherwise)


def working_image(
    name: str, img: np.ndarray, work_size: tuple[int, int] | None
) -> tuple[np.ndarray, tuple[float, float]]:
    """The image ``name`` works on and its scale (working pixels per camera pixel)."""
    if name == TRUTH:
        return img, (1.0, 1.0)
    work = resize_for_tracker(img, work_size)
    h, w = img.shape[:2]
    return work, (work.shape[1] / w, work.shape[0] / h)


def _unscale(raw: Any, scale: tuple[float, float]) -> Box:
    return Box(*(float(v) for v in raw)).scaled(1.0 / scale[0], 1.0 / scale[1])


class TrackerRun:
    """One tracker instance from its init: the working image, the scale, the update."""

    def __init__(
        self,
        name: str,
        tracker: Tracker,
        scale: tuple[float, float],
        work_size: tuple[int, int] | None,
        deadline_s: float = DEADLINE_S,
    ) -> None:
        self.name = name
        self.tracker = tracker
        self.scale = scale
        self.work_size = work_size
        self.deadline_s = deadline_s
        self._deadline_ns = round(deadline_s * 1e9)

    @classmethod
    def start(
        cls,
        name: str,
        img: np.ndarray,
        box: Box,
        *,
        work_size: tuple[int, int] | None = None,
        params: dict[str, Any] | None = None,
        seed: int = 0,
        truth: Callable[[], Box | None] | None = None,
        deadline_s: float = DEADLINE_S,
        cancel: threading.Event | None = None,
    ) -> TrackerRun:
        """Create ``name`` (``truth``: the oracle reading ``truth()``) and initialise it on
        ``img``'s working image with ``box`` (camera pixels).  LockctlError when it cannot."""
        work, scale = working_image(name, img, work_size)
        host = _Host(params, seed, truth, deadline_s, cancel)
        return cls._init(name, work, scale, box, work_size, host)

    @classmethod
    def _init(
        cls,
        name: str,
        work: np.ndarray,
        scale: tuple[float, float],
        box: Box,
        work_size: tuple[int, int] | None,
        host: _Host,
    ) -> TrackerRun:
        if name == TRUTH:
            if host.truth is None:
                msg = "tracker 'truth' exists only with the simulator"
                raise LockctlError(msg)
            tracker = create_tracker(TRUTH, truth=host.truth)
        else:
            tracker = host.make(name)
        try:
            tracker.init(work, box.scaled(*scale))
        except BaseException:
            _close(tracker)
            raise
        return cls(name, tracker, scale, work_size, host.deadline_s)

    @property
    def isolation(self) -> str:
        """Where the tracker runs: ``process`` (a plugin) or ``in-process``."""
        return str(getattr(self.tracker, "isolation", IN_PROCESS))

    def close(self) -> None:
        """End a hosted tracker's worker now (the garbage collector would, later)."""
        _close(self.tracker)

    def cancel(self, why: str) -> None:
        """End a hosted tracker's update under way now (any thread): it fails as
        ``timeout``.  A built-in's update cannot be cut short: nothing happens."""
        fn = getattr(self.tracker, "cancel", None)
        if callable(fn):
            fn(why)

    @property
    def params(self) -> dict[str, Any]:
        return dict(getattr(self.tracker, "params", {}) or {})

    @property
    def seeds(self) -> dict[str, int]:
        return dict(getattr(self.tracker, "seeds", {}) or {})

    def update(
        self,
        img: np.ndarray,
        check: Check | None = None,
        *,
        perf: Callable[[], int] = time.perf_counter_ns,
        around: Around | None = None,
    ) -> TrackerStep:
        """Update on ``img``'s working image; the box back in camera pixels.  The failure
        is the tracker's own fault first, else ``check(tracker_ok, box)`` ("" = fine).
        ``around`` runs (before, after) the update alone (the engine's priority drop)."""
        work, _ = working_image(self.name, img, self.work_size)
        if around is not None:
            around[0]()
        m0 = time.monotonic_ns()
        t0 = perf()
        raw_ok, raw = self.tracker.update(work)
        update_ns = perf() - t0
        took = time.monotonic_ns() - m0
        if around is not None:
            around[1]()
        box = _unscale(raw, self.scale)
        ok = bool(raw_ok)
        failure, error = self.tracker.failure, self.tracker.error
        if not failure and took > self._deadline_ns:
            failure = TIMEOUT
            error = f"update took {took / 1e9:.3f} s, past the {self.deadline_s:g} s deadline"
        if not failure and check is not None:
            failure = check(ok, box)
        return TrackerStep(ok, box, int(update_ns), failure, error)


class _Host:
    """How a lock's trackers are made: parameters, seed, oracle, deadline, cancel."""

    def __init__(
        self,
        params: dict[str, Any] | None,
        seed: int,
        truth: Callable[[], Box | None] | None,
        deadline_s: float,
        cancel: threading.Event | None,
    ) -> None:
        self.params, self.seed, self.truth = params, seed, truth
        self.deadline_s = check_deadline(deadline_s)
        self.cancel = cancel

    def make(self, name: str) -> Any:
        return host_tracker(
            name,
            params=self.params,
            seed=self.seed,
            deadline_s=self.deadline_s,
            cancel=self.cancel,
        )


def _close(tracker: Any) -> None:
    close = getattr(tracker, "close", None)
    if callable(close):
        close()


class LockStart(NamedTuple):
    run: TrackerRun
    box: Box  # the box the tracker was initialised on (the ROI, after any MOSSE probe)
    reference: Box  # the deviation reference
    source: str  # REF_TRACKER or REF_ROI


def start_lock(
    name: str,
    img: np.ndarray,
    box: Box,
    *,
    work_size: tuple[int, int] | None = None,
    params: dict[str, Any] | None = None,
    seed: int = 0,
    truth: Callable[[], Box | None] | None = None,
    probe_size: bool = True,
    own_reference: bool = True,
    deadline_s: float = DEADLINE_S,
    cancel: threading.Event | None = None,
) -> LockStart:
    """The lock on ``img`` with ``box`` (camera pixels): the tracker and its deviation
    reference (see the module doc).  ``probe_size``: try MOSSE box sizes near ``box``
    (live; replay starts on the recorded ROI as it is).  ``own_reference=False``: no
    probe for the reference, which is then ``box`` (replay has the recorded one).
    LockctlError when the tracker cannot start.  ``deadline_s``: each update's deadline;
    ``cancel``: set, a hosted tracker's waits end at once (the engine's close)."""
    work, scale = working_image(name, img, work_size)
    size = (img.shape[1], img.shape[0])
    host = _Host(params, seed, truth, deadline_s, cancel)
    first: Box | None = None
    if not own_reference:
        pass
    elif probe_size and name in FIRST_UPDATE_PROBE:
        box, first = probe_box(name, work, box, scale, size, params=params, seed=seed)
    elif fixed_scale(name):
        try:
            first = lock_reference(name, work, box, scale, params=params, seed=seed, host=host)
        except LockctlError:
            first = None  # the real init reports its own error; the reference falls back
    run = TrackerRun._init(name, work, scale, box, work_size, host)
    if first is None:
        return LockStart(run, box, box, REF_ROI)
    return LockStart(run, box, first, REF_TRACKER)


def probe_box(
    name: str,
    work: np.ndarray,
    box: Box,
    scale: tuple[float, float],
    size: tuple[int, int],
    *,
    params: dict[str, Any] | None = None,
    seed: int = 0,
) -> tuple[Box, Box]:
    """MOSSE fails from its very first update for some box sizes (measured: e.g. 76-80,
    102-108, 126-128 px at 640x480).  Probe a throwaway instance on the lock frame and,
    if it fails, grow or shrink the box about its centre by a few pixels until it holds;
    the real tracker is then created fresh, so replay sees the same init.  Returns the
    box to init on and the probe's box on the lock frame (the deviation reference)."""
    for d in PROBE_STEPS:
        cand = Box(box.x - d / 2, box.y - d / 2, box.w + d, box.h + d)
        if not cand.is_valid() or not cand.inside(*size):
            continue
        first = lock_reference(name, work, cand, scale, params=params, seed=seed)
        if first is not None:
            return cand, first
    msg = (
        f"{name} fails on its first update with this box ({fmt_box(box)}) "
        "and sizes near it: draw another box"
    )
    raise LockctlError(msg)


def lock_reference(
    name: str,
    work: np.ndarray,
    box: Box,
    scale: tuple[float, float] = (1.0, 1.0),
    *,
    params: dict[str, Any] | None = None,
    seed: int = 0,
    host: _Host | None = None,
) -> Box | None:
    """The tracker's own box for ``box`` (camera pixels): what a throwaway ``name`` tracker,
    seeded ``seed``, reports when initialised on ``work`` (the working image, ``scale``
    working pixels per camera pixel) and updated once on that same image.  None when that
    update fails or gives no usable box.  Seeding is per call (lockctl.trackers.opencv), so a real
    tracker created afterwards is unaffected; replay can call this on the recorded lock
    frame and ``roi`` to get the recorded ``ref_box`` back."""
    host = host or _Host(params, seed, None, DEADLINE_S, None)
    probe = host.make(name)  # a plugin in a worker process of its own, under the deadline
    try:
        probe.init(work, box.scaled(*scale))
        ok, raw = probe.update(work)
    finally:
        _close(probe)
    got = _unscale(raw, scale)
    if getattr(probe, "failure", ""):
        return None
    if not ok or not got.is_valid() or not all(math.isfinite(v) for v in got):
        return None
    return got


def fmt_box(box: Box) -> str:
    return ",".join(f"{v:g}" if math.isfinite(v) else str(v) for v in box)
