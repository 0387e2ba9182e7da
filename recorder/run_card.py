"""The figures of one finished run, read back from its recording: the campaign's verdict card.

Today's verdict of a run is how its lock ended (``recorder.campaign.ended_of``: operator,
planned, track lost with its reason, a failsafe, the e-stop) and the run's summary: how
long the lock held, how many frames the tracker processed per second, the median
position error (the recorded deviation's |(dX, dY)| in pixels) and the median |dYaw|, and
the protocol's steps the operator marked (``mark`` events with a ``step``), in order.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any, NamedTuple

from recorder.campaign import ended_of


class Marked(NamedTuple):
    step: str
    cue_to_key_s: float


class RunCard(NamedTuple):
    file: str
    ended: str
    lock_s: float
    processed: int
    median_position_px: float  # nan when nothing was processed
    median_yaw_deg: float
    marked: tuple[Marked, ...]

    @property
    def processed_fps(self) -> float:
        return self.processed / self.lock_s if self.lock_s > 0 else 0.0

    def lines(self) -> list[str]:
        """The card's text, one figure a line (fits 80 columns)."""

        def num(v: float, unit: str, digits: int = 1) -> str:
            return f"{v:.{digits}f} {unit}" if math.isfinite(v) else "-"

        marks = ", ".join(f"{m.step} ({m.cue_to_key_s:+.1f} s)" for m in self.marked) or "none"
        return [
            f"run         {self.file}",
            f"lock        {self.lock_s:.1f} s, {self.processed_fps:.1f} fps processed",
            f"ended       {self.ended}",
            f"median err  position {num(self.median_position_px, 'px')}, "
            f"yaw {num(self.median_yaw_deg, 'deg', 2)}",
            f"marked      {len(self.marked)}: {marks}",
        ]


def _median(values: list[float]) -> float:
    vals = sorted(v for v in values if math.isfinite(v))
    if not vals:
        return math.nan
    mid = len(vals) // 2
    return vals[mid] if len(vals) % 2 else (vals[mid - 1] + vals[mid]) / 2.0


def run_card(path: Path) -> RunCard:
    """The card of the finished recording ``path`` (RecorderError when it does not open)."""
    from recorder.read.reader import open_recording

    start = end = None
    processed = 0
    pos: list[float] = []
    yaw: list[float] = []
    marked: list[Marked] = []
    with open_recording(path, strict=False) as rec:
        last = rec.end_ns if hasattr(rec, "end_ns") else None
        for r in rec.records(["/lock/event", "/lock/track", "/lock/deviation"], skip_damaged=True):
            kind = getattr(r, "kind", None)
            if kind is not None:
                detail: dict[str, Any] = _detail(r.detail)
                if kind == "lock_start" and start is None:
                    start = r.stamp_ns
                elif kind in ("lock_stop", "estop") and start is not None and end is None:
                    end = r.stamp_ns
                elif kind == "mark" and "step" in detail:
                    marked.append(
                        Marked(str(detail["step"]), float(detail.get("cue_to_key_s", math.nan)))
                    )
            elif hasattr(r, "dyaw"):
                pos.append(math.hypot(r.dx, r.dy))
                yaw.append(abs(math.degrees(r.dyaw)))
            elif start is not None and end is None:
                processed += 1
    if end is None:
        end = last if last is not None else start
    lock_s = (end - start) / 1e9 if start is not None and end is not None else 0.0
    return RunCard(
        path.name,
        ended_of(path),
        max(0.0, lock_s),
        processed,
        _median(pos),
        _median(yaw),
        tuple(marked),
    )


def _detail(text: str) -> dict[str, Any]:
    try:
        out = json.loads(text or "{}")
    except ValueError:
        return {}
    return out if isinstance(out, dict) else {}
