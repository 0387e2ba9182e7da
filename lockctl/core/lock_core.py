"""LockCore: the paper's control loop as one pure step, free of threads, sockets and clocks.

``LockCore.step(frame, attitude, now_ns) -> StepOutput`` takes a decoded frame (the decode
of the recorded bytes, the one rule), the attitude the controller should use and the time,
and returns what the tracker saw, whether the failure check passed, the deviation, the
MANUAL_CONTROL to send and the records to write.  Its only state is the tracker, the
failure detector and the PI integrators, so the same sequence of inputs gives the same
outputs: the live engine drives it from its control thread, a benchmark drives it in
virtual time (``replay.bench.closed_loop``).  The tracker step inside it (init on the working
image at scale, update, box back to camera pixels, the MOSSE box probe, the deviation
reference) is ``lockctl.core.tracking``, which replay calls too, so both step the same way.

What a failed check does is the lost-track policy (``lockctl.core.lost_policy``: ``stop``,
the default, ``coast``, ``trust``); a coasting lock stays ``locked`` and sends neutral.

States (``lockctl.core.lock_state.LockState``): ``idle`` (no lock: neutral), ``locked``
(tracking and commanding), ``lost`` (the track, the link, the video or the disk failed:
neutral, and it stays neutral until the operator locks again), ``stopped`` (e-stop or
shut down: neutral).

The PI integral is scaled by the real time step, taken from the stamps of the frames the
tracker processed (clamped to ``MAX_DT_S`` so a stall cannot wind the integral up).

The deviations are taken against the *tracker's* box for the operator's ROI
(``LockCore.track_ref``) for the trackers with a fixed window (``TRACKER_REFERENCE``): a
throwaway instance of the same tracker, seeded the same, is initialised on the lock frame
and updated once on that same frame, and the box it reports is the reference.  MOSSE
snaps its window to FFT-friendly sizes and shifts its centre (a 118x118 ROI is reported as
120x120, 123x232 as 125x240 with the centre up to 6.6 px off, the same on every later
frame); KCF truncates to whole pixels.  Against the ROI those are constant deviations of a
tracker that never moved, and the PI integrators wind up on them (MOSSE's vehicle backed
away 3-8 m in 60 s).  Trackers that follow scale (CSRT, MedianFlow, TLD) keep the ROI:
their first box is a transient estimate (CSRT's is ~5 px smaller and back to the ROI's
size within frames, measured), so taking it would shift the lock point instead.
The reference is recorded in ``lock_start`` (``ref_box``, ``ref_source``) and in every
``DeviationRecord.ref_box``, so dX, dY, dS can be recomputed from the recording alone.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable, Sequence
from typing import Any, NamedTuple, Protocol

import numpy as np

from lockctl.core.control import NEUTRAL, Controller, Gains, ManualControl
from lockctl.core.deviation import Deviation, compute_deviation
from lockctl.core.failure import FailureConfig, FailureDetector
from lockctl.core.lock_records import command_record, deviation_record, event, track_record
from lockctl.core.lock_state import LockState
from lockctl.core.lost_policy import (
    COAST_TIMEOUT_S,
    DEFAULT_POLICY,
    RESUME_FRAMES,
    check_policy,
    first_flag_grace,
    ignored,
    stops,
)
from lockctl.core.tracking import (
    FIRST_UPDATE_PROBE,
    PROBE_STEPS,
    REF_ROI,
    REF_TRACKER,
    RESIZE_METHOD,
    TRACKER_REFERENCE,
    TrackerRun,
    fmt_box,
    lock_reference,
    start_lock,
)
from lockctl.errors import LockctlError
from lockctl.geometry import Box
from lockctl.trackers.isolation import DEADLINE_S, check_deadline
from lockctl.trackers.protocol import Tracker
from lockctl.trackers.registry import tracker_name
from recorder.records import EventRecord, ImuRecord, Record

MAX_DT_S = 0.5
#: the tracker step lives in lockctl.core.tracking; these names stay importable from here
__all__ = [
    "FIRST_UPDATE_PROBE",
    "MAX_DT_S",
    "PROBE_STEPS",
    "REF_ROI",
    "REF_TRACKER",
    "TRACKER_REFERENCE",
    "CoreFrame",
    "Frame",
    "LockCore",
    "StepOutput",
    "event",
    "lock_reference",
    "pick_attitude",
]


class Frame(Protocol):
    """What a step needs of a frame (``lockctl.video.sources.VideoFrame`` has it)."""

    @property
    def seq(self) -> int: ...
    @property
    def stamp_ns(self) -> int: ...
    @property
    def frame_bgr(self) -> np.ndarray | None: ...


class CoreFrame(NamedTuple):
    """A frame for callers without a video source (virtual time, tests)."""

    seq: int
    stamp_ns: int
    frame_bgr: np.ndarray


class StepOutput(NamedTuple):
    state: LockState
    command: ManualControl
    frame_seq: int
    box: Box | None  # the box used (camera pixels), None when nothing was tracked
    ref_box: Box | None
    deviation: Deviation | None
    failure: str  # "" or the reason this step lost the track
    update_ns: int  # the tracker's own update time (0 when it did not run)
    records: tuple[Record, ...]  # Track/Deviation/Command/Event records, in order
    events: tuple[EventRecord, ...]

    @property
    def neutral(self) -> bool:
        return tuple(self.command) == tuple(NEUTRAL)


def pick_attitude(history: Sequence[ImuRecord], stamp_ns: int) -> ImuRecord | None:
    """The newest attitude at (not after) the frame's stamp; the oldest one if all are later."""
    best = None
    for att in history:
        if att.stamp_ns <= stamp_ns and (best is None or att.stamp_ns >= best.stamp_ns):
            best = att
    if best is None and history:
        best = min(history, key=lambda a: a.stamp_ns)
    return best


def _parts(out: Any) -> tuple[ManualControl, tuple[Any, ...], tuple[Any, ...], tuple[Any, ...]]:
    """(command, p, i, saturated) of a Controller output."""
    cmd = out.command
    return ManualControl(*(int(v) for v in cmd)), tuple(out.p), tuple(out.i), tuple(out.saturated)


class LockCore:
    """One lock at a time: tracker, failure check, deviation and PI control (pure step)."""

    def __init__(
        self,
        *,
        tracker: str = "csrt",
        gains: Gains,
        work_size: tuple[int, int] | None = None,
        failure: FailureConfig | None = None,
        tracker_params: dict[str, Any] | None = None,
        seed: int = 0,
        truth: Callable[[], Box | None] | None = None,
        perf: Callable[[], int] = time.perf_counter_ns,
        controller: Controller | None = None,
        around_update: tuple[Callable[[], None], Callable[[], None]] | None = None,
        deadline_s: float = DEADLINE_S,
        cancel: threading.Event | None = None,
        policy: str = DEFAULT_POLICY,
    ) -> None:
        #: what a failed check does (lockctl.core.lost_policy): stop, coast or trust
        self.policy = check_policy(policy)
        self._coast_since: int | None = None  # coasting: the stamp of the first failed frame
        self._good = 0  # coasting: consecutive frames that passed every check
        self.tracker_name = tracker_name(tracker)  # a plugin's spec becomes its name
        # every update's deadline (a later one fails as "timeout"); cancel: the engine's
        # close ends a plugin's wait at once (lockctl.core.tracking, lockctl.trackers.isolation)
        self.deadline_s = check_deadline(deadline_s)
        self.cancel = cancel
        self.work_size = (int(work_size[0]), int(work_size[1])) if work_size else None
        self.failure_config = failure or FailureConfig()
        self.tracker_params = dict(tracker_params or {})
        self.seed = seed
        self._truth = truth
        self._perf = perf
        # (before, after) the tracker's update: the engine drops its real-time priority
        # for the CPU-bound update and takes it back for the command
        self.around_update = around_update
        self.gains = gains
        self.controller = controller or Controller(gains)
        self.state: LockState = LockState.IDLE
        self.run: TrackerRun | None = None  # the tracker of the current lock
        self.ref_box: Box | None = None  # the operator's box (after any MOSSE probe)
        # what dX, dY, dS are taken against: the tracker's own box for ref_box (see the
        # module docstring); ref_box when the tracker cannot give one (truth, probe failed)
        self.track_ref: Box | None = None
        self.ref_source = REF_ROI
        self.ref_yaw = 0.0
        self.box: Box | None = None
        self.deviation: Deviation | None = None
        self.command: ManualControl = NEUTRAL
        self._detector: FailureDetector | None = None
        self._last_stamp = 0
        self.frame_size: tuple[int, int] | None = None
        self.lock_seq = -1
        self._steps = 0  # tracker updates since the lock

    @property
    def coasting(self) -> bool:
        """Locked but paused by the ``coast`` policy: neutral, the tracker going on."""
        return self._coast_since is not None

    @property
    def tracker(self) -> Tracker | None:
        """The current lock's tracker (its params, seeds, provenance), None when unlocked."""
        return self.run.tracker if self.run is not None else None

    # -- operator actions ---------------------------------------------------------------
    def set_tracker(self, name: str) -> None:
        if self.state == LockState.LOCKED:
            msg = "change the tracker only while not locked"
            raise LockctlError(msg)
        self.tracker_name = tracker_name(name)

    def set_gains(self, gains: Gains, now_ns: int) -> EventRecord:
        self.gains = gains
        self.controller.set_gains(gains)
        return event(now_ns, "gains_changed", gains=gains.to_dict())

    def lock(self, frame: Frame, box: Box, attitude: ImuRecord | None, now_ns: int) -> StepOutput:
        """Init the tracker on ``frame`` with ``box`` (camera pixels); the reference is set."""
        img = frame.frame_bgr
        if img is None:
            msg = "no decoded camera frame to lock on yet"
            raise LockctlError(msg)
        h, w = img.shape[:2]
        try:
            box = Box(*(float(v) for v in box))
        except (TypeError, ValueError):
            msg = f"no usable box to lock on ({box!r}): give x, y, w, h"
            raise LockctlError(msg) from None
        if not box.is_valid() or not box.inside(w, h):
            msg = f"box {fmt_box(box)} is not inside the {w}x{h} camera frame"
            raise LockctlError(msg)
        requested = box
        started = start_lock(
            self.tracker_name,
            img,
            box,
            work_size=self.work_size,
            params=self.tracker_params or None,
            seed=self.seed,
            truth=self._truth,
            deadline_s=self.deadline_s,
            cancel=self.cancel,
        )
        box = started.box
        self.run, self.frame_size = started.run, (w, h)
        self._detector = FailureDetector(w, h, self.failure_config, tracker=self.tracker_name)
        self._detector.reset(box)  # the failure tests keep the operator's box, as replay's
        self.controller.reset()
        self.ref_box = self.box = box
        self.track_ref, self.ref_source = started.reference, started.source
        self.ref_yaw = attitude.yaw if attitude is not None else 0.0
        self.deviation, self.command = None, NEUTRAL
        self._last_stamp = frame.stamp_ns
        self.lock_seq, self._steps = frame.seq, 0
        self._coast_since, self._good = None, 0
        self.state = LockState.LOCKED
        detail = self.lock_detail(box, attitude)
        if box != requested:
            detail["requested_roi"] = list(requested)
        ev = event(now_ns, "lock_start", frame.seq, **detail)
        cmd = command_record(frame.stamp_ns, frame.seq, self.state)
        return self._out(frame.seq, "", 0, (ev, cmd), (ev,))

    def lock_detail(self, box: Box, attitude: ImuRecord | None) -> dict[str, Any]:
        run = self.run
        return {
            "roi": list(box),
            "ref_box": list(self.track_ref or box),
            "ref_source": self.ref_source,
            "tracker": self.tracker_name,
            "policy": self.policy,
            "params": run.params if run is not None else {},
            "seeds": run.seeds if run is not None else {},
            "ref_yaw": self.ref_yaw,
            "attitude_stamp_ns": attitude.stamp_ns if attitude is not None else 0,
            "working_size": list(self.work_size) if self.work_size else None,
            "resize": RESIZE_METHOD if self.work_size else None,
        }

    def unlock(self, now_ns: int, reason: str = "operator", frame_seq: int = -1) -> StepOutput:
        """The operator stops: neutral, state idle."""
        was = self.state
        self._drop_track(LockState.IDLE)
        ev = event(now_ns, "lock_stop", frame_seq, reason=reason, was=was)
        return self._neutral_out(now_ns, frame_seq, (ev,))

    def fail(self, now_ns: int, kind: str, frame_seq: int = -1, **detail: Any) -> StepOutput:
        """An outside failsafe (link_lost, video_stalled, disk_error, ...): neutral, lost."""
        evs: tuple[EventRecord, ...] = ()
        if self.state == LockState.LOCKED:
            self._drop_track(LockState.LOST)
            evs = (event(now_ns, kind, frame_seq, **detail),)
        return self._neutral_out(now_ns, frame_seq, evs)

    def estop(self, now_ns: int, frame_seq: int = -1) -> StepOutput:
        was = self.state
        self._drop_track(LockState.STOPPED)
        return self._neutral_out(now_ns, frame_seq, (event(now_ns, "estop", frame_seq, was=was),))

    # -- the step -----------------------------------------------------------------------
    def step(self, frame: Frame, attitude: ImuRecord | None, now_ns: int) -> StepOutput:
        """One processed frame.  Not locked: neutral and no tracker work."""
        if self.state != LockState.LOCKED or self.run is None or frame.frame_bgr is None:
            return self._neutral_out(frame.stamp_ns, frame.seq, (), with_command=False)
        assert self._detector is not None
        self._steps += 1
        # the failure: a plugin's own fault first (lockctl.trackers.protocol), then the tests
        st = self.run.update(
            frame.frame_bgr, self._detector.check, perf=self._perf, around=self.around_update
        )
        raw_box, raw_ok, reason, update_ns = st.box, st.tracker_ok, st.failure, st.update_ns
        if ignored(self.policy, reason):
            reason = ""  # trust: only the tracker's flag and a box leaving the frame stop
        ok = reason == ""
        used = raw_box if ok else (self.box or raw_box)
        stamp, seq = frame.stamp_ns, frame.seq
        coasting = self._coast_since is not None
        if coasting and stamp - (self._coast_since or 0) > COAST_TIMEOUT_S * 1e9:
            reason, ok, used = "coast_timeout", False, self.box or raw_box
        elif not ok and not stops(self.policy, reason):
            return self._coast(frame, raw_ok, reason, raw_box, update_ns, now_ns)
        elif not ok and first_flag_grace(self.policy, reason, self._steps == 1):
            return self._first_flag(frame, raw_ok, reason, raw_box, update_ns, now_ns)
        track = track_record(
            stamp, seq, self.tracker_name, raw_ok, reason, used, raw_box, update_ns
        )
        if not ok:
            # the failsafe: neutral on this very frame, no thrust until the operator relocks
            why = {"error": st.error} if st.error else {}
            self._drop_track(LockState.LOST)
            ev = event(
                now_ns,
                "track_lost",
                seq,
                reason=reason,
                box=list(raw_box),
                first_update=self._steps == 1,
                **why,
            )
            cmd = command_record(stamp, seq, self.state)
            return self._out(seq, reason, update_ns, (track, ev, cmd), (ev,), box=used)
        if coasting:
            self._good += 1
            if self._good < RESUME_FRAMES:  # not yet: neutral, the box not steered on
                cmd = command_record(stamp, seq, self.state)
                return self._out(seq, "", update_ns, (track, cmd), (), box=raw_box)
            self._coast_since, self._good = None, 0
            self.controller.reset()
            self._last_stamp = stamp
            resumed = event(now_ns, "track_resume", seq, box=list(raw_box))
            out = self._steer(frame, attitude, raw_box, track, update_ns)
            return out._replace(records=(resumed, *out.records), events=(resumed,))
        return self._steer(frame, attitude, used, track, update_ns)

    def _coast(
        self,
        frame: Frame,
        raw_ok: bool,
        reason: str,
        raw_box: Box,
        update_ns: int,
        now_ns: int,
    ) -> StepOutput:
        """A failed frame under ``coast``: neutral, the tracker goes on (lost_policy)."""
        stamp, seq = frame.stamp_ns, frame.seq
        evs: tuple[EventRecord, ...] = ()
        if self._coast_since is None:
            self._coast_since = stamp
            self.controller.reset()
            evs = (event(now_ns, "track_coast", seq, reason=reason, box=list(raw_box)),)
        self._good = 0
        return self._held_neutral(frame, raw_ok, reason, raw_box, update_ns, evs)

    def _first_flag(
        self,
        frame: Frame,
        raw_ok: bool,
        reason: str,
        raw_box: Box,
        update_ns: int,
        now_ns: int,
    ) -> StepOutput:
        """The tracker's flag on its first update under ``stop`` (lost_policy): neutral on
        this frame, the lock's box held, the lock going on; the PI loops start afresh."""
        ev = event(now_ns, "track_first_flag", frame.seq, reason=reason, box=list(raw_box))
        self.controller.reset()
        self._last_stamp = frame.stamp_ns
        return self._held_neutral(frame, raw_ok, reason, raw_box, update_ns, (ev,))

    def _held_neutral(
        self,
        frame: Frame,
        raw_ok: bool,
        reason: str,
        raw_box: Box,
        update_ns: int,
        evs: tuple[EventRecord, ...],
    ) -> StepOutput:
        """A failed frame that does not end the lock: neutral, no deviation, the last good
        box held (the box that failed is recorded as the raw one), ``evs`` with it."""
        stamp, seq = frame.stamp_ns, frame.seq
        self.command, self.deviation = NEUTRAL, None
        held = self.box or raw_box
        track = track_record(
            stamp, seq, self.tracker_name, raw_ok, reason, held, raw_box, update_ns
        )
        cmd = command_record(stamp, seq, self.state)
        return self._out(seq, "", update_ns, (track, *evs, cmd), evs, box=held)

    def _steer(
        self, frame: Frame, attitude: ImuRecord | None, used: Box, track: Record, update_ns: int
    ) -> StepOutput:
        """A frame that passed every check: deviation, PI and the command."""
        stamp, seq = frame.stamp_ns, frame.seq
        yaw = attitude.yaw if attitude is not None else self.ref_yaw
        assert self.track_ref is not None
        dev = compute_deviation(self.track_ref, used, yaw, self.ref_yaw)
        dt = min(max((stamp - self._last_stamp) / 1e9, 0.0), MAX_DT_S)
        self._last_stamp = stamp
        command, p, i, sat = _parts(self.controller.update(dev, dt))
        self.box, self.deviation, self.command = used, dev, command
        devrec = deviation_record(
            stamp, seq, self.track_ref, used, dev, yaw, self.ref_yaw, attitude
        )
        cmd = command_record(stamp, seq, self.state, command, p, i, sat)
        return self._out(seq, "", update_ns, (track, devrec, cmd), ())

    # -- helpers ------------------------------------------------------------------------
    def _drop_track(self, state: LockState) -> None:
        self.state = state
        self._coast_since, self._good = None, 0
        run, self.run = self.run, None
        if run is not None:
            run.close()  # a plugin's worker ends now (an update still waiting ends with it)
        self.command = NEUTRAL
        self.controller.reset()

    def _neutral_out(
        self, stamp: int, seq: int, evs: tuple[EventRecord, ...], *, with_command: bool = True
    ) -> StepOutput:
        recs: tuple[Record, ...] = evs
        if with_command and seq >= 0:
            recs = (*evs, command_record(stamp, seq, self.state))
        return self._out(seq, "", 0, recs, evs)

    def _out(
        self,
        seq: int,
        failure: str,
        update_ns: int,
        recs: tuple[Record, ...],
        evs: tuple[EventRecord, ...],
        box: Box | None = None,
    ) -> StepOutput:
        return StepOutput(
            self.state,
            self.command,
            seq,
            box or self.box,
            self.ref_box,
            self.deviation,
            failure,
            int(update_ns),
            recs,
            evs,
        )
