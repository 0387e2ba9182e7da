"""Tracking metrics of a replay run, vectorised over frames.

Definitions (what rovlock reports, since the paper leaves some open):

- position error: the Euclidean distance between the reference box centre and the
  tracked box centre, ``sqrt(dX^2 + dY^2)`` in pixels (dX, dY as in the control law);
- IoU: intersection over union of two ``(x, y, w, h)`` boxes, 0 when either is empty;
- success curve and AUC (OTB): the share of frames whose IoU with the reference
  exceeds each threshold of ``THRESHOLDS`` (0, 0.05, ..., 1); the AUC is the mean
  of that curve (0..1);
- precision at 20 px (OTB): the share of frames whose centre error against the
  reference is at most 20 px;
- failures per 100 frames (VOT): failures counted over the processed frames, scaled
  to 100 frames; with re-initialisation the tracker is started again after each
  failure (see ``replay.runner``), without it a run fails at most once;
- fidelity: the share of frames, among those that have both a replayed and a live
  box, where the two boxes are exactly equal (bit for bit, as floats), in percent.

Frames without a box (NaN) are left out of every statistic above.

The field's scores (``field_scores``), as the OTB and GOT-10k toolkits compute them, are
over every frame of a lock where the target is visible, a frame with no tracker box
(stopped, lost, coasting) counting as IoU 0 and an infinite centre error:

- ``success_auc``: OTB's success score, the mean over the 21 thresholds 0, 0.05, .., 1
  of the share of frames with IoU > t (``got10k.experiments.otb``);
- ``precision_20px``: OTB's precision, the share of frames with a centre error <= 20 px;
- ``norm_precision``: LaSOT's and TrackingNet's normalised precision: the centre error
  divided by the true box's size per axis, sqrt((dx/w)^2 + (dy/h)^2); the mean over the
  51 thresholds 0, 0.01, .., 0.5 of the share of frames at most that far (got10k has
  none; this is pytracking's ``threshold_set_center_norm`` curve and its mean);
- ``ao``, ``sr50``, ``sr75``: GOT-10k's average overlap and success rates at 0.5 and
  0.75, over IoUs of the boxes clipped to the frame first, as got10k's ``rect_iou``
  with ``bound`` does (``got10k.experiments.got10k``);
- ``score_frames``: how many frames they are over.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

#: IoU thresholds of the success curve (OTB: 0 to 1 in steps of 0.05)
THRESHOLDS = np.linspace(0.0, 1.0, 21)
#: the centre-error threshold of the precision score, px
PRECISION_PX = 20.0


def as_boxes(boxes: Sequence[Sequence[float]] | np.ndarray) -> np.ndarray:
    """An (N, 4) float array of x, y, w, h (rows of NaN stand for no box)."""
    arr = np.asarray(boxes, dtype=float)
    if arr.size == 0:
        return np.zeros((0, 4))
    if arr.ndim != 2 or arr.shape[1] != 4:
        msg = f"boxes must be an (N, 4) array of x, y, w, h, got shape {arr.shape}"
        raise ValueError(msg)
    return arr


def centres(boxes: np.ndarray) -> np.ndarray:
    b = as_boxes(boxes)
    return np.stack([b[:, 0] + b[:, 2] / 2.0, b[:, 1] + b[:, 3] / 2.0], axis=1)


def position_error(
    dx: np.ndarray | Sequence[float], dy: np.ndarray | Sequence[float]
) -> np.ndarray:
    """sqrt(dX^2 + dY^2), px."""
    return np.hypot(np.asarray(dx, dtype=float), np.asarray(dy, dtype=float))


def centre_error(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distance between the centres of two box arrays, px (NaN where either is missing)."""
    d = centres(a) - centres(b)
    return np.hypot(d[:, 0], d[:, 1])


def iou(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise IoU of two (N, 4) box arrays (NaN where either box is missing)."""
    a = as_boxes(a)
    b = as_boxes(b)
    ax2, ay2 = a[:, 0] + a[:, 2], a[:, 1] + a[:, 3]
    bx2, by2 = b[:, 0] + b[:, 2], b[:, 1] + b[:, 3]
    iw = np.clip(np.minimum(ax2, bx2) - np.maximum(a[:, 0], b[:, 0]), 0.0, None)
    ih = np.clip(np.minimum(ay2, by2) - np.maximum(a[:, 1], b[:, 1]), 0.0, None)
    inter = iw * ih
    area_a = np.clip(a[:, 2], 0.0, None) * np.clip(a[:, 3], 0.0, None)
    area_b = np.clip(b[:, 2], 0.0, None) * np.clip(b[:, 3], 0.0, None)
    union = area_a + area_b - inter
    with np.errstate(invalid="ignore", divide="ignore"):
        out = np.where(union > 0, inter / np.where(union > 0, union, 1.0), 0.0)
    missing = np.isnan(a).any(axis=1) | np.isnan(b).any(axis=1)
    out[missing] = np.nan
    return out


def success_curve(ious: np.ndarray, thresholds: np.ndarray = THRESHOLDS) -> np.ndarray:
    """Share of frames with IoU > t for each threshold t (NaN frames left out)."""
    v = np.asarray(ious, dtype=float)
    v = v[~np.isnan(v)]
    if v.size == 0:
        return np.full(len(thresholds), np.nan)
    return (v[None, :] > np.asarray(thresholds)[:, None]).mean(axis=1)


def success_auc(ious: np.ndarray, thresholds: np.ndarray = THRESHOLDS) -> float:
    """Area under the success curve, 0..1 (NaN when no frame has a reference)."""
    curve = success_curve(ious, thresholds)
    return float(np.mean(curve)) if not np.isnan(curve).all() else float("nan")


def precision_at(errors: np.ndarray, threshold_px: float = PRECISION_PX) -> float:
    """Share of frames with a centre error at most ``threshold_px`` (0..1)."""
    v = np.asarray(errors, dtype=float)
    v = v[~np.isnan(v)]
    return float(np.mean(v <= threshold_px)) if v.size else float("nan")


#: thresholds of the normalised precision curve (LaSOT / TrackingNet: 0 to 0.5 in 51)
NORM_THRESHOLDS = np.linspace(0.0, 0.5, 51)
SCORE_COLUMNS = (
    "success_auc",
    "precision_20px",
    "norm_precision",
    "ao",
    "sr50",
    "sr75",
    "score_frames",
)


def clip_boxes(boxes: np.ndarray, bound: tuple[float, float]) -> np.ndarray:
    """Boxes clipped to a ``bound`` = (width, height) frame exactly as got10k's
    ``rect_iou(..., bound=...)`` does (x, y into [0, W] / [0, H], then w, h into what is
    left of the frame)."""
    b = as_boxes(boxes).copy()
    w, h = bound
    b[:, 0] = np.clip(b[:, 0], 0, w)
    b[:, 1] = np.clip(b[:, 1], 0, h)
    b[:, 2] = np.clip(b[:, 2], 0, w - b[:, 0])
    b[:, 3] = np.clip(b[:, 3], 0, h - b[:, 1])
    return b


def normalised_centre_error(boxes: np.ndarray, truth: np.ndarray) -> np.ndarray:
    """Centre error scaled by the true box's width and height per axis (LaSOT)."""
    d = centres(boxes) - centres(truth)
    t = as_boxes(truth)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.hypot(d[:, 0] / t[:, 2], d[:, 1] / t[:, 3])


def field_scores(
    boxes: np.ndarray,
    truth: np.ndarray,
    visible: np.ndarray,
    bound: tuple[float, float] | None = None,
) -> dict[str, float]:
    """The field's scores of a lock (``SCORE_COLUMNS``, see the module doc): ``boxes``
    the tracker's box at every frame (NaN rows: no box), ``truth`` the true boxes,
    ``visible`` where the target is visible (the frames scored), ``bound`` the frame
    size for GOT-10k's clipping (None: no clipping)."""
    sel = np.asarray(visible, dtype=bool) & np.isfinite(as_boxes(truth)).all(axis=1)
    b, t = as_boxes(boxes)[sel], as_boxes(truth)[sel]
    n = len(b)
    if n == 0:
        return {c: (0 if c == "score_frames" else math.nan) for c in SCORE_COLUMNS}
    none = np.isnan(b).any(axis=1)
    ious = np.where(none, 0.0, np.nan_to_num(iou(b, t), nan=0.0))
    errs = np.where(none, np.inf, centre_error(b, t))
    norm = np.where(none, np.inf, normalised_centre_error(b, t))
    if bound is not None:
        clipped = np.where(none[:, None], 0.0, clip_boxes(np.nan_to_num(b), bound))
        ao_ious = np.where(none, 0.0, np.nan_to_num(iou(clipped, clip_boxes(t, bound))))
    else:
        ao_ious = ious
    return {
        "success_auc": float(np.mean(ious[:, None] > THRESHOLDS[None, :])),
        "precision_20px": float(np.mean(errs <= PRECISION_PX)),
        "norm_precision": float(np.mean(norm[:, None] <= NORM_THRESHOLDS[None, :])),
        "ao": float(np.mean(ao_ious)),
        "sr50": float(np.mean(ao_ious > 0.5)),
        "sr75": float(np.mean(ao_ious > 0.75)),
        "score_frames": n,
    }


def failures_per_100(failures: int, frames: int) -> float:
    return 100.0 * failures / frames if frames > 0 else float("nan")


def fidelity(replayed: np.ndarray, live: np.ndarray) -> tuple[float, int]:
    """(percent of exactly equal boxes, number of frames compared).

    Only rows where both boxes are present count.  Equality is exact float
    equality of all four values: a replay that reproduces the live run gives 100.
    """
    r = as_boxes(replayed)
    lv = as_boxes(live)
    both = ~(np.isnan(r).any(axis=1) | np.isnan(lv).any(axis=1))
    n = int(both.sum())
    if n == 0:
        return float("nan"), 0
    equal = np.all(r[both] == lv[both], axis=1)
    return 100.0 * float(equal.mean()), n


def nan_stat(values: np.ndarray, kind: str) -> float:
    """median | mean | p95 of the finite values, NaN when there are none."""
    v = np.asarray(values, dtype=float)
    v = v[np.isfinite(v)]
    if v.size == 0:
        return float("nan")
    if kind == "median":
        return float(np.median(v))
    if kind == "mean":
        return float(np.mean(v))
    if kind == "p95":
        return float(np.percentile(v, 95))
    msg = f"unknown statistic {kind!r}"
    raise ValueError(msg)
