"""The failure criterion of a replay run (the paper gives none; this is rovlock's).

A processed frame is *failed* when the first of these holds:

1. the live failure detector (``lockctl.core.failure.FailureDetector``, with the
   configuration recorded at lock start when there is one, else its documented
   defaults) reports a reason: ``tracker`` (the tracker's own flag),
   ``outside`` (box out of the frame), ``degenerate`` (empty or non-finite box),
   ``shrink`` / ``grow`` (scale collapse or blow-up against the reference),
   ``jump`` (implausible step); as live under the ``stop`` policy, the tracker's flag
   on its first update after a (re)start is no failure
   (``lockctl.core.lost_policy.first_flag_grace``);
2. ``error``: the position error sqrt(dX^2 + dY^2) stays above
   ``error_bound`` (a fraction of the frame diagonal, default 0.25, i.e. 200 px
   at 640x480) for longer than ``hold_s`` (default 3 s of recorded time), i.e. the
   vehicle drifted away from the target as far as the tracker can tell;
3. ``truth`` (simulator recordings only): the tracked box does not overlap the
   true target box at all (IoU 0, VOT's failure) for longer than
   ``truth_hold_s`` (default 0.5 s) while the target is visible.

A run is FAIL when any of its processed frames failed; the first failed frame
and its reason are reported.  With VOT-style re-initialisation the tracker is
started again ``reinit_skip`` frames after a failure and failures are counted.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields
from typing import Any, NamedTuple

from lockctl.core.lost_policy import first_flag_grace
from lockctl.geometry import Box


@dataclass(frozen=True)
class FailCriterion:
    error_bound: float = 0.25  # fraction of the frame diagonal
    hold_s: float = 3.0
    truth_hold_s: float = 0.5
    use_detector: bool = True
    reinit: bool = False  # VOT-style re-initialisation after a failure
    reinit_skip: int = 5  # frames skipped before re-initialising (VOT: 5)

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> FailCriterion:
        names = {f.name for f in fields(cls)}
        return cls(**{k: v for k, v in data.items() if k in names})


def make_detector(
    frame_w: int, frame_h: int, config: dict[str, Any] | None, *, tracker: str = ""
) -> Any:
    """The live FailureDetector with the recorded (or default) configuration, for the boxes
    of ``tracker`` (the oracle's get no jump test, as live: lockctl.core.failure)."""
    from lockctl.core.failure import FailureConfig, FailureDetector

    if config:
        names = {f.name for f in fields(FailureConfig)}
        cfg = FailureConfig(**{k: v for k, v in config.items() if k in names})
    else:
        cfg = FailureConfig()
    return FailureDetector(frame_w, frame_h, cfg, tracker=tracker)


class FailureJudge:
    """Applies ``FailCriterion`` frame by frame; one judge per lock segment.  ``tracker``:
    whose boxes are judged (the oracle's get no jump test, as live: lockctl.core.failure)."""

    def __init__(
        self,
        frame_w: int,
        frame_h: int,
        criterion: FailCriterion,
        detector_config: dict[str, Any] | None = None,
        *,
        tracker: str = "",
    ) -> None:
        self.criterion = criterion
        self.bound_px = criterion.error_bound * math.hypot(frame_w, frame_h)
        self._detector = (
            make_detector(frame_w, frame_h, detector_config, tracker=tracker)
            if criterion.use_detector
            else None
        )
        self._over_since: int | None = None
        self._lost_since: int | None = None
        self._reference: Box | None = None
        self._judged = 0  # frames judged since the (re)start: the first has a grace

    def reset(self, ref_box: Box, reference: Box | None = None) -> None:
        """A new start: the detector's scale and jump tests start from ``ref_box`` (the box
        the tracker starts on); the position error is measured from ``reference``, the
        deviation reference of the lock (``LockCore.track_ref`` or the ROI; default
        ``ref_box``), by replay and the closed-loop bench alike."""
        if self._detector is not None:
            self._detector.reset(ref_box)
        if reference is not None or self._reference is None:
            self._reference = reference if reference is not None else ref_box
        self._over_since = None
        self._lost_since = None
        self._judged = 0

    def position_error(self, box: Box) -> float:
        """The centre distance of ``box`` from the deviation reference, px: what the
        ``error`` rule judges and what is reported as position_error_px."""
        ref = self._reference
        assert ref is not None, "reset() first"
        return math.hypot(ref.cx - box.cx, ref.cy - box.cy)

    def stop_reason(self, tracker_ok: bool, box: Box) -> str:
        """ "" or the live detector's reason for this frame (what stops a lock live, under
        the ``stop`` policy: the tracker's flag on its first update does not,
        lockctl.core.lost_policy.first_flag_grace)."""
        self._judged += 1
        if self._detector is not None:
            reason = str(self._detector.check(tracker_ok, box) or "")
        else:
            reason = "" if tracker_ok else "tracker"
        return "" if first_flag_grace("stop", reason, self._judged == 1) else reason

    def rule_reason(self, stamp_ns: int, position_error: float, truth_iou: float | None) -> str:
        """ "" or the criterion's own rule that fired (``error``, ``truth``), on a frame the
        detector passed."""
        if math.isfinite(position_error) and position_error > self.bound_px:
            if self._over_since is None:
                self._over_since = stamp_ns
            if stamp_ns - self._over_since > self.criterion.hold_s * 1e9:
                return "error"
        else:
            self._over_since = None
        if truth_iou is not None and math.isfinite(truth_iou):
            if truth_iou <= 0.0:
                if self._lost_since is None:
                    self._lost_since = stamp_ns
                if stamp_ns - self._lost_since > self.criterion.truth_hold_s * 1e9:
                    return "truth"
            else:
                self._lost_since = None
        return ""

    def check(
        self,
        stamp_ns: int,
        tracker_ok: bool,
        box: Box,
        position_error: float,
        truth_iou: float | None = None,
    ) -> str:
        """ "" when the frame is fine, else the failure reason."""
        return self.stop_reason(tracker_ok, box) or self.rule_reason(
            stamp_ns, position_error, truth_iou
        )


class JudgedStep(NamedTuple):
    """One processed frame, judged (``judge_step``)."""

    reason: str  # "" or the failure: the plugin's fault, the detector's stop, or a rule's
    stop: str  # "" or what stops a lock live: the plugin's fault or the detector's reason
    position_error: float  # px, against the deviation reference
    iou_truth: float  # with the true box; NaN without a visible one
    centre_error_truth: float  # px; NaN without a visible true box


def judge_step(
    judge: FailureJudge,
    stamp_ns: int,
    tracker_ok: bool,
    box: Box,
    truth: Box | None,
    *,
    truth_visible: bool = True,
    own_failure: str = "",
    position_error: float | None = None,
) -> JudgedStep:
    """The one judgement of a processed frame, for replay, the bench and the dataset index:
    the tracker's own fault (``own_failure``: exception, malformed) first, then the live
    detector, then the criterion's rules; and the figures the scores and the verdict are
    computed from.  ``truth``: the true box, or None; the truth rule counts it only while
    ``truth_visible`` (the target in view).  ``position_error``: the recorded one when there is one
    (the dataset index), else measured from the judge's deviation reference."""
    err = judge.position_error(box) if position_error is None else position_error
    if truth is not None:
        iou = truth.iou(box)
        ce = math.hypot(truth.cx - box.cx, truth.cy - box.cy)
    else:
        iou = ce = math.nan
    stop = own_failure or judge.stop_reason(tracker_ok, box)
    judged = iou if truth is not None and truth_visible else None
    reason = stop or judge.rule_reason(stamp_ns, err, judged)
    return JudgedStep(reason, stop, err, iou, ce)
