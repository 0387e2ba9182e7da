"""Per-frame rows and the summary row of one closed-loop bench run (replay/bench/closed_loop.py).

The summary row has replay's summary columns (``replay.report.tables.SUMMARY_COLUMNS``, pace
``closedloop``, reference ``truth``; the field's scores over every frame after the lock
frame where the target is visible, a lost or stopped lock holding no box) and the
simulator's own: ``true_position_error_m``
(median distance of the vehicle from where it was at the lock, over every frame after
the lock), ``true_position_error_m_max``, ``true_yaw_error_rad`` (median), the
``processed_fps`` in virtual time, ``lost_at_s`` (seconds from the lock to a loss),
``seed``, ``duration_s`` and ``cost_ms``.  All of it follows from the seeds and the
cost model; wall-clock figures are kept apart.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pandas as pd

from lockctl.core.deviation import wrap_pi
from lockctl.core.lock_state import LockState
from replay import metrics as M
from replay.summary import FrameFigures, RunIdent, RunSummary
from replay.verdict import judge_frames

PACE = "closedloop"


def frame_row(
    spec: Any, k: int, st: int, truth: Any, lock_pose: tuple, yaw: float, core: Any
) -> dict[str, Any]:
    x0, y0, z0, yaw0 = lock_pose
    tb = truth.box
    return {
        "frame_seq": k,
        "stamp_ns": st,
        "processed": False,
        "tracker_ok": False,
        "failure": "",
        "x": math.nan,
        "y": math.nan,
        "w": math.nan,
        "h": math.nan,
        "position_error_px": math.nan,
        "yaw_error_rad": wrap_pi(yaw - core.ref_yaw),
        "iou_truth": math.nan,
        "centre_error_truth_px": math.nan,
        "truth_visible": bool(truth.visible),
        **dict(
            zip(
                ("truth_x", "truth_y", "truth_w", "truth_h"),
                tuple(tb) if tb is not None else (math.nan,) * 4,
                strict=True,
            )
        ),
        "true_position_error_m": math.sqrt(
            (truth.x - x0) ** 2 + (truth.y - y0) ** 2 + (truth.z - z0) ** 2
        ),
        "true_yaw_error_rad": abs(wrap_pi(truth.yaw - yaw0)),
        "phase": truth.phase,
        "state": LockState(core.state).value,  # a plain string column, as before the enum
        "coasting": bool(getattr(core, "coasting", False)),  # paused (lost_policy coast)
    }


def frame_table(spec: Any, rows: list[dict[str, Any]]) -> pd.DataFrame:
    df = pd.DataFrame(rows)
    name = spec.name
    ident = {
        "recording": name.filename,
        "acquisition": name.stem,
        "experiment": f"{spec.disturbance}-disturb-{spec.object}",
        "tracker": spec.tracker,
        "pace": PACE,
    }
    for k, v in reversed(ident.items()):
        df.insert(0, k, v)
    return df


def run_summary(
    spec: Any,
    df: pd.DataFrame,
    fail: tuple[int, str] | None,
    lock_k: int,
    n_frames: int,
    fps: float,
    lock_box: Any = None,
    bound: tuple[float, float] | None = None,
    stop: tuple[int, str] | None = None,
    paused: int | None = None,
) -> RunSummary:
    """The run's ``RunSummary`` (replay.summary) from its frame rows; ``stop``: the frame
    the lock was stopped on and why (LockCore's failure), None when it held."""
    name = spec.name
    proc = df[df["processed"]] if len(df) else df
    locked_s = (n_frames - lock_k - 1) / fps  # the frames after the lock frame
    true_pos = df["true_position_error_m"].to_numpy(float)
    true_yaw = df["true_yaw_error_rad"].to_numpy(float)
    lost = df[df["state"] != LockState.LOCKED]
    j = judge_frames(df, lock_box, stop, paused, spec.object)
    held, truth, visible, the_stop, verdict, lost_object = j
    return RunSummary(
        ident=RunIdent(
            recording=name.filename,
            acquisition=name.stem,
            experiment=f"{spec.disturbance}-disturb-{spec.object}",
            disturbance=spec.disturbance,
            object=spec.object,
            repeat=spec.repeat,
            recorded_tracker=spec.tracker,
            tracker=spec.tracker,
            pace=PACE,
        ),
        segments=1,
        frames=max(int(len(df)) - 1, 0),  # after the lock frame, as replay counts a segment
        processed=int(len(proc)),
        figures=FrameFigures(
            position_px=proc["position_error_px"].to_numpy(float),
            yaw_rad=proc["yaw_error_rad"].to_numpy(float),
            boxes=held,
            truth=truth,
            visible=visible,
            bound=bound,
        ),
        failures=(fail,) if fail is not None else (),
        reinit=False,
        reference="truth",
        verdict=verdict,
        stop=the_stop,
        stop_classes=(verdict.stop_class,) if the_stop is not None else (),
        extra={
            "seed": spec.seed,
            "duration_s": spec.duration_s,
            "cost_ms": spec.cost_ms,
            "policy": getattr(spec, "policy", "stop"),
            "processed_fps": len(proc) / locked_s if locked_s > 0 else math.nan,
            "true_position_error_m": M.nan_stat(true_pos, "median"),
            "true_position_error_m_max": float(np.nanmax(true_pos)) if true_pos.size else math.nan,
            "true_yaw_error_rad": M.nan_stat(true_yaw, "median"),
            "lost_at_s": (int(lost["frame_seq"].iloc[0]) - lock_k) / fps if len(lost) else math.nan,
            "lost_object": lost_object.tracker_fail,
            "lost_object_reason": lost_object.tracker_reason,
        },
    )
