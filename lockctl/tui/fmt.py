"""Small formatting helpers shared by the panels (units, angles, missing values)."""

from __future__ import annotations

import math

DASH = "–"


def num(value: float | None, fmt: str = "+.1f", unit: str = "") -> str:
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return DASH
    return f"{value:{fmt}}{unit}"


def degrees(rad: float | None, fmt: str = "+.1f") -> str:
    if rad is None or not math.isfinite(rad):
        return DASH
    return f"{math.degrees(rad):{fmt}}°"


def size_bytes(n: int | None) -> str:
    if n is None:
        return DASH
    value = float(n)
    for unit in ("B", "KB", "MB", "GB"):
        if value < 1000 or unit == "GB":
            return f"{value:.0f} {unit}" if unit == "B" else f"{value:.1f} {unit}"
        value /= 1000
    return f"{value:.1f} TB"  # pragma: no cover


def duration(seconds: float | None) -> str:
    if seconds is None or not math.isfinite(seconds):
        return DASH
    s = int(seconds)
    h, rem = divmod(s, 3600)
    m, s = divmod(rem, 60)
    return f"{h}:{m:02d}:{s:02d}" if h else f"{m:02d}:{s:02d}"
