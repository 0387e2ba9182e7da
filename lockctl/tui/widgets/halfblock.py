"""Camera frames as terminal cells: fitting, box overlays and half-block strips.

One terminal cell shows two image pixels stacked: the upper one as the foreground
of "▀", the lower one as its background, so a cell of the usual 1:2 aspect holds
two square pixels.  Everything here is pure (no widget), so the frame worker can
resize off the event loop and the tests can check the geometry exactly.

Truecolor styles are cached per quantised colour pair (5 bits a channel): live
video of a pool changes slowly, so most cells reuse a style and its ANSI codes.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
from rich.color import Color
from rich.segment import Segment
from rich.style import Style
from textual.strip import Strip

from lockctl.geometry import Box

#: RGB colours of the overlays: the paper draws the reference red, the tracker blue.
REF_RGB = (235, 40, 40)
TRACK_RGB = (40, 110, 255)
DRAFT_RGB = (255, 220, 0)
BACKGROUND_RGB = (12, 12, 16)

_QBITS = 5
_QSHIFT = 8 - _QBITS
_QMASK = (1 << _QBITS) - 1
_HALF = 1 << (_QSHIFT - 1)
_MAX_STYLES = 60_000
_colors: dict[int, Color] = {}
_styles: dict[int, Style] = {}


@dataclass(frozen=True)
class Fit:
    """Where a frame_w x frame_h camera image sits in a grid of cols x (2 * rows) pixels."""

    cols: int
    rows: int
    frame_w: int
    frame_h: int
    scale: float  # grid pixels per camera pixel
    img_w: int
    img_h: int
    off_x: int
    off_y: int

    @classmethod
    def compute(cls, cols: int, rows: int, frame_w: int, frame_h: int) -> Fit:
        cols, rows = max(cols, 1), max(rows, 1)
        fw, fh = max(frame_w, 1), max(frame_h, 1)
        scale = min(cols / fw, 2 * rows / fh)
        img_w = max(1, min(cols, round(fw * scale)))
        img_h = max(1, min(2 * rows, round(fh * scale)))
        off_x = (cols - img_w) // 2
        off_y = ((2 * rows - img_h) // 2) & ~1  # even: the image starts on a cell boundary
        return cls(cols, rows, fw, fh, scale, img_w, img_h, off_x, off_y)

    def cell_to_camera(self, col: int, row: int) -> tuple[float, float]:
        """Camera pixel at the centre of a terminal cell, clamped to the frame."""
        gx = col + 0.5
        gy = 2 * row + 1.0
        px = (gx - self.off_x) / self.scale
        py = (gy - self.off_y) / self.scale
        return min(max(px, 0.0), float(self.frame_w)), min(max(py, 0.0), float(self.frame_h))

    def camera_to_grid(self, x: float, y: float) -> tuple[float, float]:
        return self.off_x + x * self.scale, self.off_y + y * self.scale


def resize_for(frame_bgr: np.ndarray, fit: Fit) -> np.ndarray:
    """The frame shrunk to the fitted size, as RGB (INTER_AREA: no aliasing shimmer)."""
    small = cv2.resize(frame_bgr, (fit.img_w, fit.img_h), interpolation=cv2.INTER_AREA)
    return np.ascontiguousarray(small[:, :, ::-1])


def compose(
    small_rgb: np.ndarray | None,
    fit: Fit,
    boxes: list[tuple[Box, tuple[int, int, int]]],
) -> np.ndarray:
    """The whole pixel grid (2*rows, cols, 3): letterboxed image with box outlines."""
    grid = np.empty((2 * fit.rows, fit.cols, 3), dtype=np.uint8)
    grid[:] = BACKGROUND_RGB
    if small_rgb is not None:
        h = min(small_rgb.shape[0], grid.shape[0] - fit.off_y)
        w = min(small_rgb.shape[1], grid.shape[1] - fit.off_x)
        grid[fit.off_y : fit.off_y + h, fit.off_x : fit.off_x + w] = small_rgb[:h, :w]
    for box, rgb in boxes:
        draw_box(grid, fit, box, rgb)
    return grid


def draw_box(grid: np.ndarray, fit: Fit, box: Box, rgb: tuple[int, int, int]) -> None:
    """A one-pixel outline of a camera-pixel box on the grid, clipped to the image."""
    if not box.is_valid():
        return
    x0, y0 = fit.camera_to_grid(box.x, box.y)
    x1, y1 = fit.camera_to_grid(box.x + box.w, box.y + box.h)
    lo_x, lo_y = fit.off_x, fit.off_y
    hi_x, hi_y = fit.off_x + fit.img_w - 1, fit.off_y + fit.img_h - 1
    ix0, iy0 = round(x0), round(y0)
    ix1, iy1 = max(round(x1) - 1, ix0), max(round(y1) - 1, iy0)
    cx0, cx1 = max(ix0, lo_x), min(ix1, hi_x)
    cy0, cy1 = max(iy0, lo_y), min(iy1, hi_y)
    if cx0 > cx1 or cy0 > cy1:
        return
    if lo_y <= iy0 <= hi_y:
        grid[iy0, cx0 : cx1 + 1] = rgb
    if lo_y <= iy1 <= hi_y:
        grid[iy1, cx0 : cx1 + 1] = rgb
    if lo_x <= ix0 <= hi_x:
        grid[cy0 : cy1 + 1, ix0] = rgb
    if lo_x <= ix1 <= hi_x:
        grid[cy0 : cy1 + 1, ix1] = rgb


def _color(code: int) -> Color:
    color = _colors.get(code)
    if color is None:
        r = ((code >> (2 * _QBITS)) & _QMASK) << _QSHIFT | _HALF
        g = ((code >> _QBITS) & _QMASK) << _QSHIFT | _HALF
        b = (code & _QMASK) << _QSHIFT | _HALF
        color = _colors[code] = Color.from_rgb(r, g, b)
    return color


def _style(key: int) -> Style:
    style = _styles.get(key)
    if style is None:
        if len(_styles) > _MAX_STYLES:
            _styles.clear()
        top, bottom = key >> (3 * _QBITS), key & ((1 << (3 * _QBITS)) - 1)
        style = _styles[key] = Style.from_color(_color(top), _color(bottom))
    return style


def to_strips(grid: np.ndarray) -> list[Strip]:
    """Half-block strips, one per terminal row, from a (2*rows, cols, 3) RGB grid."""
    q = (grid >> _QSHIFT).astype(np.int64)
    code = (q[..., 0] << (2 * _QBITS)) | (q[..., 1] << _QBITS) | q[..., 2]
    keys = (code[0::2] << (3 * _QBITS)) | code[1::2]
    cols = grid.shape[1]
    strips: list[Strip] = []
    for row in keys.tolist():
        segments: list[Segment] = []
        append = segments.append
        run_key, run_len = row[0], 0
        for key in row:
            if key == run_key:
                run_len += 1
                continue
            append(Segment("▀" * run_len, _style(run_key)))
            run_key, run_len = key, 1
        append(Segment("▀" * run_len, _style(run_key)))
        strips.append(Strip(segments, cols))
    return strips


def text_strips(lines: list[str], cols: int, rows: int, style: Style) -> list[Strip]:
    """Centred text on the background, for 'no video yet' and the like."""
    blank = Style.from_color(None, Color.from_rgb(*BACKGROUND_RGB))
    fill = blank + style
    top = max(0, (rows - len(lines)) // 2)
    out: list[Strip] = []
    for r in range(rows):
        i = r - top
        text = lines[i] if 0 <= i < len(lines) else ""
        text = text[:cols].center(cols)
        out.append(Strip([Segment(text, fill)], cols))
    return out
