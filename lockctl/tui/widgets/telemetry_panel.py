"""Deviations and commands, live, with a short history drawn as sparklines.

One line per control axis pairs the error with the command it drives (the paper's
four loops): dX -> sway y, dY -> heave z, dS -> surge x, dYaw -> yaw r.  History is
sampled once per *new* frame_seq, not per poll, so the plot is a plot of frames
(and a static engine gives a static picture, which keeps the snapshot tests exact).
"""

from __future__ import annotations

import math
from collections import deque
from typing import Any

from rich.text import Text
from textual.widget import Widget

from lockctl.engine.config import EngineSnapshot
from lockctl.tui.fmt import DASH, degrees, num

BARS = "▁▂▃▄▅▆▇█"
HISTORY = 240  # frames kept per series (8 s at 30 fps); the width decides what shows

#: (label, deviation field, unit, command label, command field, command neutral)
AXES = (
    ("dX", "dx", "px", "y sway", "y", 0),
    ("dY", "dy", "px", "z heave", "z", 500),
    ("dS", "ds", "px", "x surge", "x", 0),
    ("dYaw", "dyaw", "rad", "r yaw", "r", 0),
)


def sparkline(values: list[float], width: int) -> str:
    """The last ``width`` values as bars, symmetric about zero (mid bar = 0).

    NaN (no deviation: not locked) is a blank, so gaps in the lock show as gaps.
    """
    if width <= 0:
        return ""
    tail = values[-width:]
    finite = [abs(v) for v in tail if math.isfinite(v)]
    scale = max(finite) if finite else 0.0
    out = []
    top = len(BARS) - 1
    for v in tail:
        if not math.isfinite(v):
            out.append(" ")
        elif scale == 0.0:
            out.append(BARS[top // 2])
        else:
            level = round((v / scale + 1.0) / 2.0 * top)
            out.append(BARS[min(max(level, 0), top)])
    return "".join(out).ljust(width)


class TelemetryPanel(Widget):
    """Shows deviation and command of each snapshot; keeps their history per frame."""

    DEFAULT_CSS = """
    TelemetryPanel { height: 6; }
    """

    def __init__(self, *, id: str | None = None, classes: str | None = None) -> None:
        super().__init__(id=id, classes=classes)
        self.border_title = "deviation → command"
        self.last_seq: int = -1
        self._snap: EngineSnapshot | None = None
        self._shown: tuple[Any, Any] = (None, None)
        self._dev: dict[str, deque[float]] = {a[1]: deque(maxlen=HISTORY) for a in AXES}
        self._cmd: dict[str, deque[float]] = {a[4]: deque(maxlen=HISTORY) for a in AXES}

    def show(self, snap: EngineSnapshot) -> None:
        raw = snap.frame_seq
        seq = int(raw) if raw is not None else -1
        shown = (snap.deviation, snap.command)
        if seq == self.last_seq and shown == self._shown:
            return  # nothing new: no repaint (a static engine costs no CPU)
        self._shown = shown
        if seq != self.last_seq and seq >= 0:
            self.last_seq = seq
            dev = snap.deviation
            cmd = snap.command
            for _, field, _, _, cfield, neutral in AXES:
                value = getattr(dev, field) if dev is not None else None
                self._dev[field].append(float(value) if value is not None else math.nan)
                c = getattr(cmd, cfield) if cmd is not None else None
                self._cmd[cfield].append(float(c) - neutral if c is not None else math.nan)
        self._snap = snap
        self.refresh()

    def history(self, field: str) -> list[float]:
        """Recorded deviation history of one field (dx, dy, ds, dyaw), oldest first."""
        return list(self._dev[field])

    def command_history(self, field: str) -> list[float]:
        """Command history of one axis (x, y, z, r) about its neutral, oldest first."""
        return list(self._cmd[field])

    def render(self) -> Text:
        width = max(self.content_size.width, 20)
        half = width // 2
        spark_w = max(0, half - 17)
        snap = self._snap  # None until the first snapshot
        dev = snap.deviation if snap is not None else None
        cmd = snap.command if snap is not None else None
        t = Text(no_wrap=True, overflow="crop")
        for i, (label, field, unit, clabel, cfield, neutral) in enumerate(AXES):
            value = getattr(dev, field) if dev is not None else None
            if unit == "rad":
                shown = degrees(value, "+6.1f") if value is not None else DASH
            else:
                shown = num(value, "+6.1f")
            left = f"{label:<4} {shown:>7} "
            t.append(left, style="bold")
            t.append(sparkline(list(self._dev[field]), spark_w), style="cyan")
            t.append(" " * max(0, half - len(left) - spark_w))
            c = getattr(cmd, cfield) if cmd is not None else None
            sat = c is not None and (abs(c - neutral) >= (500 if neutral else 1000))
            right = f"{clabel:<7} {num(c, '5.0f'):>5} "
            t.append(right, style="bold red" if sat else "bold")
            t.append(
                sparkline(list(self._cmd[cfield]), max(0, width - half - len(right))),
                style="magenta",
            )
            if i < len(AXES) - 1:
                t.append("\n")
        return t
