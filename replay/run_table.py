"""The per-frame table and the summary row of one replay run (replay/runner.py).

The loop collects one tuple a frame (``ROW_NAMES``); here they become numpy columns with
the derived metrics (dX, dY, dS and the position error against the deviation reference,
IoU and centre errors against the live and the true boxes), the per-frame table
(``FRAME_COLUMNS`` in docs/replay.md) and the summary row with its statistics.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pandas as pd

from replay import metrics as M
from replay.source import SessionLog, damaged_text
from replay.summary import FrameFigures, RunIdent, RunSummary
from replay.verdict import Stop, classify_stop, displacement_bound_m, truth_verdict

#: per-frame columns as the loop collects them (one tuple a frame, columns at the end)
ROW_NAMES = (
    "segment",
    "frame_seq",
    "stamp_ns",
    "processed",
    "counted",
    "reinit",
    "tracker_ok",
    "ok",
    "failure",
    "x",
    "y",
    "w",
    "h",
    "ref_x",
    "ref_y",
    "ref_w",
    "ref_h",
    "live_x",
    "live_y",
    "live_w",
    "live_h",
    "live_ok",
    "truth_x",
    "truth_y",
    "truth_w",
    "truth_h",
    "yaw_error_rad",
    "update_ms",
)
_KINDS: dict[str, Any] = {
    **dict.fromkeys(("segment", "frame_seq", "stamp_ns"), np.int64),
    **dict.fromkeys(("processed", "counted", "reinit", "tracker_ok", "ok", "live_ok"), bool),
    "failure": object,
}


def columns(rows: list[tuple[Any, ...]]) -> dict[str, np.ndarray]:
    """The per-frame columns as numpy arrays, with the derived metrics."""
    n = len(rows)
    raw = list(zip(*rows, strict=True)) if n else [()] * len(ROW_NAMES)
    c: dict[str, np.ndarray] = {}
    for name, col in zip(ROW_NAMES, raw, strict=True):
        kind = _KINDS.get(name, float)
        c[name] = np.array(col, dtype=kind)
    box, ref, live, truth = (
        np.stack([c[p + k] for k in "xywh"], axis=1) for p in ("", "ref_", "live_", "truth_")
    )
    c_ref, c_box = M.centres(ref), M.centres(box)
    c["dx"] = c_ref[:, 0] - c_box[:, 0]
    c["dy"] = c_ref[:, 1] - c_box[:, 1]
    c["ds"] = (ref[:, 2] - box[:, 2]) / 2.0 + (ref[:, 3] - box[:, 3]) / 2.0
    c["position_error_px"] = M.position_error(c["dx"], c["dy"])
    c["iou_live"] = M.iou(box, live)
    c["iou_truth"] = M.iou(box, truth)
    c["centre_error_truth_px"] = M.centre_error(box, truth)
    c["centre_error_live_px"] = M.centre_error(box, live)
    return c


def frame_table(ident: dict[str, Any], cols: dict[str, np.ndarray]) -> pd.DataFrame:
    """The per-frame table: the run's identification columns, then ``cols``."""
    n = len(cols["frame_seq"])
    ident = {k: np.full(n, v, dtype=object) for k, v in ident.items()}
    return pd.DataFrame({**ident, **cols})


def summary_row(
    log: SessionLog,
    ident: dict[str, Any],
    cols: dict[str, np.ndarray],
    *,
    failures: list[tuple[int, str]],
    notes: list[str],
    reinit: bool,
    wall_s: float,
    bound: tuple[float, float] | None = None,
) -> dict[str, Any]:
    """The run's summary row (``replay.report.tables.SUMMARY_COLUMNS`` and the timing columns);
    ``bound``: the frame size (w, h), for GOT-10k's clipping."""
    summary = run_summary(
        log, ident, cols, failures=failures, notes=notes, reinit=reinit, bound=bound
    )
    return summary.row() | {
        **timing(cols),
        "wall_s": wall_s,
    }


def run_summary(
    log: SessionLog,
    ident: dict[str, Any],
    cols: dict[str, np.ndarray],
    *,
    failures: list[tuple[int, str]],
    notes: list[str],
    reinit: bool,
    bound: tuple[float, float] | None = None,
) -> RunSummary:
    """The run's ``RunSummary`` (replay.summary) from its per-frame columns."""
    counted, proc = cols["counted"], cols["processed"]
    boxes = np.stack([cols[k] for k in "xywh"], axis=1)
    if log.truth:
        reference = "truth"
        truth = np.stack([cols["truth_" + k] for k in "xywh"], axis=1)
        visible = ~np.isnan(truth).any(axis=1)  # a true box only while visible (runner)
    else:
        reference = "live"
        truth = np.stack([cols["live_" + k] for k in "xywh"], axis=1)
        visible = cols["live_ok"] & ~np.isnan(truth).any(axis=1)
    both = proc & ~np.isnan(cols["live_x"])
    fid, fid_n = M.fidelity(
        np.stack([cols[k][both] for k in "xywh"], axis=1),
        np.stack([cols["live_" + k][both] for k in "xywh"], axis=1),
    )
    fields = log.acq_fields
    stops = [_stop(cols, seq, reason) for seq, reason in failures if reason != "init"]
    stop = stops[0] if stops else None
    verdict = None
    classes: tuple[str, ...] = ()
    if log.truth:  # the verdict from the truth
        args = (cols["frame_seq"], cols["stamp_ns"], visible, cols["iou_truth"])
        moved = _displacement(log, ident, cols)
        bound_m = displacement_bound_m(fields["object"]) if moved is not None else math.inf
        verdict = truth_verdict(*args, stop, moved, bound_m)
        classes = tuple(classify_stop(*args, s) for s in stops)  # with --reinit: every stop
    return RunSummary(
        ident=RunIdent(
            **ident,
            disturbance=fields["disturbance"],
            object=fields["object"],
            repeat=fields["repeat"],
        ),
        segments=len(log.segments),
        frames=int(len(proc)),
        processed=int(proc.sum()),
        figures=FrameFigures(
            position_px=cols["position_error_px"][counted],
            yaw_rad=cols["yaw_error_rad"][counted],
            boxes=boxes,
            truth=truth,
            visible=visible,
            bound=bound,
        ),
        failures=tuple(failures),
        reinit=reinit,
        reference=reference,
        fidelity=fid,
        fidelity_frames=fid_n,
        truncated=log.truncated,
        damaged=damaged_text(notes),
        note="; ".join(dict.fromkeys(notes)),
        verdict=verdict,
        stop=stop,
        stop_classes=classes,
    )


def _displacement(
    log: SessionLog, ident: dict[str, Any], cols: dict[str, np.ndarray]
) -> np.ndarray | None:
    """The vehicle's true displacement from its lock, for the ``displaced`` rule, only where
    the boxes replayed are those that steered it: the recorded tracker at the recorded pace
    (the live run, as the bench judged it).  Another tracker, or another pace, replays open
    loop over the recorded vehicle's motion, which its boxes did not cause: None."""
    if ident.get("tracker") != ident.get("recorded_tracker") or ident.get("pace") != "recorded":
        return None
    starts = {seg.index: seg.start_seq for seg in log.segments}
    locks = np.array([starts.get(int(i), -1) for i in cols["segment"]], dtype=np.int64)
    return log.displacement_m(cols["frame_seq"], locks)


def _stop(cols: dict[str, np.ndarray], seq: int, reason: str) -> Stop:
    """A failure of the run as a stop, with the IoU of its box with the true box."""
    at = np.flatnonzero(cols["frame_seq"] == seq)
    i = int(at[0]) if at.size else -1
    return Stop(
        seq,
        reason,
        float(cols["iou_truth"][i]) if i >= 0 else math.nan,
        bool(i >= 0 and np.isfinite(cols["truth_x"][i])),
    )


def timing(cols: dict[str, np.ndarray]) -> dict[str, float]:
    """The machine-dependent columns (``TIMING_COLUMNS`` but wall_s)."""
    upd = cols["update_ms"][cols["processed"]]
    upd = upd[np.isfinite(upd)]
    return {
        "fps": len(upd) / (upd.sum() / 1e3) if upd.size and upd.sum() > 0 else math.nan,
        "update_ms_median": M.nan_stat(upd, "median"),
        "update_ms_mean": M.nan_stat(upd, "mean"),
    }
