"""The results model of one run: a typed ``RunSummary``, from which the summary columns
(``replay.report.tables.SUMMARY_COLUMNS``) are derived, for replay (replay/run_table.py)
and the closed-loop bench (replay/bench/rows.py) alike.

Each builder fills the same fields from its own per-frame data (replay's numpy columns,
the bench's frame rows); ``RunSummary.row()`` is the only place the columns are computed,
so a column means the same in every summary.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from replay import metrics as M
from replay.verdict import Stop, Verdict, without_truth


@dataclass(frozen=True)
class RunIdent:
    """What run this is: the recording, its acquisition fields, the tracker, the pace."""

    recording: str
    acquisition: str
    experiment: str
    disturbance: str
    object: str
    repeat: int
    recorded_tracker: str
    tracker: str
    pace: str

    def columns(self) -> dict[str, Any]:
        return {
            "recording": self.recording,
            "acquisition": self.acquisition,
            "experiment": self.experiment,
            "disturbance": self.disturbance,
            "object": self.object,
            "repeat": self.repeat,
            "recorded_tracker": self.recorded_tracker,
            "tracker": self.tracker,
            "pace": self.pace,
        }


@dataclass(frozen=True)
class FrameFigures:
    """The per-frame figures the statistics are over (float arrays, NaN: no figure).

    ``position_px`` and ``yaw_rad``: the frames the statistics count (replay: counted;
    bench: processed).  The scores (``replay.metrics.field_scores``) are over every frame
    of the lock: ``boxes`` the tracker's box at each (NaN: none, after a stop),
    ``truth`` the reference box (the true box, or the live one), ``visible`` where the
    reference is there (the target in view), ``bound`` the frame size (GOT-10k clips)."""

    position_px: np.ndarray
    yaw_rad: np.ndarray
    boxes: np.ndarray
    truth: np.ndarray
    visible: np.ndarray
    bound: tuple[float, float] | None = None


@dataclass(frozen=True)
class RunSummary:
    ident: RunIdent
    segments: int
    frames: int
    processed: int
    figures: FrameFigures
    #: every failure (frame, reason), the first one first
    failures: tuple[tuple[int, str], ...]
    reinit: bool
    reference: str  # what the scores compare with: "truth" or "live"
    fidelity: float = math.nan
    fidelity_frames: int = 0
    truncated: bool = False
    damaged: str = ""
    note: str = ""
    #: the verdict from the truth (replay.verdict); None: the stop or the error rule
    verdict: Verdict | None = None
    #: the stop (what ended the lock), with its IoU with the truth; None: no stop
    stop: Stop | None = None
    #: every stop classed by the truth: (right, false, unclear); () without truth
    stop_classes: tuple[str, ...] = ()
    #: builder-specific columns after the common ones (bench: seed, true errors, ...)
    extra: dict[str, Any] = field(default_factory=dict)

    @property
    def first_failure(self) -> tuple[int, str] | None:
        return self.failures[0] if self.failures else None

    def row(self) -> dict[str, Any]:
        """The summary row: the common columns, then ``extra``.  ``fail`` is the verdict
        (``system_fail``), ``stopped`` the stop."""
        fig, first = self.figures, self.first_failure
        verdict = self.verdict or without_truth(first)
        stop = self.stop
        return {
            **self.ident.columns(),
            "segments": self.segments,
            "frames": self.frames,
            "processed": self.processed,
            "median_position_error_px": M.nan_stat(fig.position_px, "median"),
            "mean_position_error_px": M.nan_stat(fig.position_px, "mean"),
            "p95_position_error_px": M.nan_stat(fig.position_px, "p95"),
            "median_yaw_error_rad": M.nan_stat(np.abs(fig.yaw_rad), "median"),
            "fail": verdict.system_fail,
            "first_failed_frame": verdict.system_frame,
            "fail_reason": verdict.system_reason,
            "criterion_fail": first is not None,
            "criterion_fail_reason": first[1] if first else "",
            "criterion_failed_frame": first[0] if first else None,
            "failures": len(self.failures),
            "failures_per_100": M.failures_per_100(len(self.failures), self.processed),
            "reinit": self.reinit,
            "reference": self.reference,
            **verdict.columns(),
            "stopped": stop is not None,
            "stop_reason": stop.reason if stop else "",
            "stop_frame": stop.frame if stop else None,
            "stop_iou": stop.iou if stop else math.nan,
            "stops": len(self.stop_classes) if self.verdict else len(self.failures),
            "stops_right": self.stop_classes.count("right"),
            "stops_false": self.stop_classes.count("false"),
            "stops_unclear": self.stop_classes.count("unclear"),
            **M.field_scores(fig.boxes, fig.truth, fig.visible, fig.bound),
            "fidelity": self.fidelity,
            "fidelity_frames": self.fidelity_frames,
            "truncated": self.truncated,
            "damaged": self.damaged,
            "note": self.note,
            **self.extra,
        }
