"""The verdict of a run: did the position lock fail, as the paper judged it (the vehicle
lost the object)?  Kept apart from the *stop* (what made the engine send neutral and end
the lock: the live detector, ``lockctl.core.failure``, or a plugin's fault).

With the simulator's truth (``kind`` ``truth``), over the frames after the lock frame:

- ``out_of_view``: the target is not in the camera's view for longer than ``VIEW_S``;
- ``no_overlap``: the box the lock holds does not overlap the true box at all (IoU 0,
  VOT's failure) for longer than ``OVERLAP_S``;
- ``displaced``: the vehicle is truly farther than ``displacement_bound_m`` from where
  it was at the lock for longer than ``DISPLACED_S`` (the bench; replay of the recorded
  tracker at the recorded pace and the dataset index, where the boxes judged are those
  that steered the vehicle: ``SessionLog.displacement_m``; another tracker replayed
  open loop did not move the vehicle, so it is not judged on the vehicle's motion).

``tracker_fail``: the tracker lost the target while the lock held it: one of the above
before the stop, or a *right* stop (below).  ``system_fail``: the vehicle is no longer
held: ``tracker_fail``, or any stop (a stop of a good track is a system failure, not a
tracker failure), or one of the above after the stop.  ``fail`` in the summary is
``system_fail``.

In replay the criterion's rules (``error``, ``truth``) end the tracking of a segment like
the detector's reasons, so the first failure of any kind is the run's stop there; in the
bench the stop is LockCore's (the live detector), and the rules only fill the
``criterion_fail`` columns (the old FAIL, kept beside the verdict).

``judge_frames`` builds both verdicts of a run from its frame rows (the bench's layout,
lock frame first): the verdict, and the one without the displacement rule
(``lost_object``), for the bench, the dataset index and the README's script.

Without truth (``kind`` ``stop+error``: a real pool), the verdict is the stop or the
criterion's error rule (replay.criterion): system and tracker verdicts are the same.

The detector against the truth (detector.csv): a stop is *right* when the tracker had
truly lost the target: the box that failed the check has an IoU with the true box below
``LOST_IOU``, or the target was out of view, or some box the lock held in the
``WINDOW_S`` before the stop was (the loss came first, the check caught it late); it is
*false* when that box still overlapped the true box well (IoU at least ``GOOD_IOU``);
else *unclear*.  A *missed loss*: the tracker lost the target (out of view, no overlap,
displaced) with no stop (nor a ``coast`` pause) within ``WINDOW_S`` after.

Why these bounds: 1 s is 30 frames at 30 fps, longer than any push of the paper's
protocol takes to move the target across a frame edge and back (1.5 s pushes of 30 cm
or 30 deg, the lock pulling back); a target out of view or untouched by the box for a
whole second is lost, not jittering at an edge.  The displacement bound is half the
camera's stand-off from the target at the lock (``STAND_OFF_M``: 1.5 m for the
structure, 1.7 m for the ladder, lockctl.sim.render.scene.start_camera): that far
forward the target's image is twice its size (the detector's own ``max_scale``), that
far back two thirds of it, and that far sideways its centre sits f * 0.5 = 190 px off
the image centre at 640x480 and 80 deg (60 % of the half-width: a 120 px target is at
the edge).  It must hold for ``DISPLACED_S`` = 3 s: the ``with`` series' pushes carry a
well-held vehicle up to ~0.8 m from the lock point for a fraction of a second, the
target in view and tracked throughout (measured: 5 of 20 runs of docs/bench.md's small
sweep crossed 0.75 m for 8-20 frames); a push lasts 1.5 s, and a vehicle still beyond
the bound 1.5 s after that has drifted away, not been pushed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np
import pandas as pd

from lockctl.core.lock_state import LockState
from replay import metrics as M

VIEW_S = 1.0
OVERLAP_S = 1.0
DISPLACED_S = 3.0
WINDOW_S = 1.0
LOST_IOU = 0.1
GOOD_IOU = 0.5
#: the camera's distance from the target's front at the lock, m (scene.start_camera)
STAND_OFF_M = {"s": 1.5, "l": 1.7}
TRUTH, STOP_ERROR = "truth", "stop+error"
#: replay's criterion rules: verdicts of their own, not the live detector's stops
RULES = ("error", "truth")


def displacement_bound_m(obj: str) -> float:
    """Half the stand-off from the target (module doc); 0.75 m for an unknown object."""
    return 0.5 * STAND_OFF_M.get(obj, 1.5)


@dataclass(frozen=True)
class Stop:
    frame: int
    reason: str
    iou: float  # of the box that failed the check with the true box (NaN: no truth)
    visible: bool  # the target in view at the stop


@dataclass(frozen=True)
class Verdict:
    kind: str
    system_fail: bool = False
    system_reason: str = ""
    system_frame: int | None = None
    tracker_fail: bool = False
    tracker_reason: str = ""
    tracker_frame: int | None = None
    stop_class: str = ""  # right | false | unclear | "" (no stop, or no truth)
    missed_loss: bool = False

    def columns(self) -> dict[str, object]:
        return {
            "verdict": self.kind,
            "system_fail": self.system_fail,
            "system_fail_reason": self.system_reason,
            "tracker_fail": self.tracker_fail,
            "tracker_fail_reason": self.tracker_reason,
            "tracker_failed_frame": self.tracker_frame,
            "stop_class": self.stop_class,
            "missed_loss": self.missed_loss,
        }


def stop_at(
    frame: int,
    reason: str,
    seqs: np.ndarray,
    raw: np.ndarray,
    truth: np.ndarray,
    visible: np.ndarray,
) -> Stop:
    """The stop on ``frame`` for ``reason``, from per-frame arrays over ``seqs``: the IoU of
    the box that failed the check (``raw``, (N, 4)) with the true box (0 where the tracker
    gave none), and whether the target was in view; NaN and not in view when ``frame`` is
    not among ``seqs``."""
    at = np.flatnonzero(np.asarray(seqs) == frame)
    if not at.size:
        return Stop(frame, reason, math.nan, False)
    i = int(at[0])
    iou = float(np.nan_to_num(M.iou(raw[i : i + 1], truth[i : i + 1]), nan=0.0)[0])
    return Stop(frame, reason, iou, bool(visible[i]))


def without_truth(first: tuple[int, str] | None) -> Verdict:
    """The verdict of a recording without truth: the stop or the error rule."""
    if first is None:
        return Verdict(STOP_ERROR)
    return Verdict(STOP_ERROR, True, first[1], first[0], True, first[1], first[0])


def _held_for(cond: np.ndarray, stamps: np.ndarray, hold_ns: float) -> int | None:
    """Index of the first frame where ``cond`` has held for longer than ``hold_ns``."""
    since: int | None = None
    for i in range(len(cond)):
        if cond[i]:
            since = stamps[i] if since is None else since
            if stamps[i] - since > hold_ns:
                return i
        else:
            since = None
    return None


def _index(seqs: np.ndarray, frame: int | None) -> int | None:
    if frame is None:
        return None
    at = np.flatnonzero(seqs >= frame)
    return int(at[0]) if at.size else len(seqs)


def classify_stop(
    seqs: np.ndarray, stamps_ns: np.ndarray, visible: np.ndarray, held_iou: np.ndarray, stop: Stop
) -> str:
    """right | false | unclear: a stop judged by the truth (module doc)."""
    seqs = np.asarray(seqs, dtype=np.int64)
    if len(seqs) == 0:
        return "right" if not stop.visible or stop.iou < LOST_IOU else "unclear"
    stamps = np.asarray(stamps_ns, dtype=np.int64)
    vis = np.asarray(visible, dtype=bool)
    iou = np.asarray(held_iou, dtype=float)
    at = np.flatnonzero(seqs >= stop.frame)
    i = int(at[0]) if at.size else len(seqs) - 1
    window = (stamps >= stamps[i] - WINDOW_S * 1e9) & (np.arange(len(seqs)) <= i)
    lost_before = bool(np.any(window & ((iou < LOST_IOU) | ~vis)))
    if not stop.visible or stop.iou < LOST_IOU or lost_before:
        return "right"
    if stop.iou >= GOOD_IOU:
        return "false"
    return "unclear"


def truth_verdict(
    seqs: np.ndarray,
    stamps_ns: np.ndarray,
    visible: np.ndarray,
    held_iou: np.ndarray,
    stop: Stop | None,
    displacement_m: np.ndarray | None = None,
    bound_m: float = math.inf,
    paused: int | None = None,
) -> Verdict:
    """The verdict from the truth over the frames after the lock frame (module doc):
    ``held_iou`` the IoU of the held box with the true box (NaN: no box or no truth);
    ``paused``: the frame a ``coast`` lock first paused on (the detector caught the loss
    there: no missed loss if that is within ``WINDOW_S``)."""
    seqs = np.asarray(seqs, dtype=np.int64)
    stamps = np.asarray(stamps_ns, dtype=np.int64)
    vis = np.asarray(visible, dtype=bool)
    iou = np.asarray(held_iou, dtype=float)
    if len(seqs) == 0:
        seqs, stamps = np.zeros(1, np.int64), np.zeros(1, np.int64)
        vis, iou = np.ones(1, bool), np.full(1, np.nan)
    events: list[tuple[int, str]] = []  # (index, reason)
    i = _held_for(~vis, stamps, VIEW_S * 1e9)
    if i is not None:
        events.append((i, "out_of_view"))
    i = _held_for(vis & (iou <= 0.0), stamps, OVERLAP_S * 1e9)
    if i is not None:
        events.append((i, "no_overlap"))
    if displacement_m is not None:
        far = np.asarray(displacement_m, dtype=float) > bound_m
        i = _held_for(far, stamps, DISPLACED_S * 1e9)
        if i is not None:
            events.append((i, "displaced"))
    events.sort()
    stop_i = None
    if stop is not None:
        at = np.flatnonzero(seqs >= stop.frame)
        stop_i = int(at[0]) if at.size else len(seqs)
    loss = next(((i, r) for i, r in events if stop_i is None or i < stop_i), None)
    stop_class = classify_stop(seqs, stamps, vis, iou, stop) if stop is not None else ""
    tracker: tuple[int, str] | None = (seqs[loss[0]], loss[1]) if loss else None
    if tracker is None and stop_class == "right":
        tracker = (stop.frame, f"lost ({stop.reason})") if stop is not None else None
    missed = False
    if loss is not None:
        caught = [i for i in (stop_i, _index(seqs, paused)) if i is not None]
        t_caught = stamps[min(min(caught), len(stamps) - 1)] if caught else None
        missed = t_caught is None or t_caught - stamps[loss[0]] > WINDOW_S * 1e9
    firsts = [(int(seqs[i]), r) for i, r in events]
    if stop is not None:
        firsts.append((stop.frame, stop.reason))
    system = min(firsts, default=None)
    return Verdict(
        TRUTH,
        system is not None,
        system[1] if system else "",
        system[0] if system else None,
        tracker is not None,
        tracker[1] if tracker else "",
        int(tracker[0]) if tracker else None,
        stop_class,
        missed,
    )


def held_boxes(df: pd.DataFrame, lock_box: Any) -> np.ndarray:
    """The box the lock holds at every frame after the lock frame: the newest processed
    box (the lock's box before the first update), none (NaN) once the lock is lost or
    stopped; as replay's frame table shows it at ``--pace recorded``."""
    after = df.iloc[1:]
    boxes = after[["x", "y", "w", "h"]].to_numpy(float)
    start = np.asarray(tuple(lock_box) if lock_box is not None else (math.nan,) * 4, float)
    held = pd.DataFrame(np.vstack([start[None, :], boxes])).ffill().to_numpy(float)[1:].copy()
    held[(after["state"] != LockState.LOCKED).to_numpy()] = math.nan
    if "coasting" in after:  # a coasting lock holds no box (issue 24)
        held[after["coasting"].to_numpy(bool)] = math.nan
    return held


class Judged(NamedTuple):
    """A run's frames after the lock frame, judged (``judge_frames``)."""

    held: np.ndarray  # (N, 4) the box the lock held (held_boxes)
    truth: np.ndarray  # (N, 4) the true box
    visible: np.ndarray  # (N,) the target in view
    stop: Stop | None
    verdict: Verdict
    lost_object: Verdict  # the verdict without the displacement rule


def judge_frames(
    df: pd.DataFrame,
    lock_box: Any,
    stop: tuple[int, str] | None,
    paused: int | None,
    obj: str,
) -> Judged:
    """The verdict of a run from its frame rows (the lock frame first), and the verdict
    without the displacement rule: whether the tracker lost the object (out of view or not
    overlapped for over 1 s while held, or a right stop), however far the vehicle moved;
    the paper's FAIL was "the tracker lost the object and the vehicle drifted away", so
    that is the count to set beside the paper's (README, issue 24).  ``stop``: the frame
    LockCore stopped on and why; ``paused``: the first frame a ``coast`` lock paused on."""
    after = df.iloc[1:]
    held = held_boxes(df, lock_box)
    truth = after[["truth_x", "truth_y", "truth_w", "truth_h"]].to_numpy(float)
    visible = after["truth_visible"].to_numpy(bool)
    seqs = after["frame_seq"].to_numpy(np.int64)
    raw = after[["x", "y", "w", "h"]].to_numpy(float)
    the_stop = stop_at(*stop, seqs, raw, truth, visible) if stop is not None else None
    judged = (seqs, after["stamp_ns"].to_numpy(np.int64), visible, M.iou(held, truth), the_stop)
    moved = after["true_position_error_m"].to_numpy(float)
    verdict = truth_verdict(*judged, moved, displacement_bound_m(obj), paused)
    lost_object = truth_verdict(*judged, None, math.inf, paused)
    return Judged(held, truth, visible, the_stop, verdict, lost_object)
