"""The camera view through a terminal graphics protocol (Kitty or Sixel, by textual-image).

Everything but the picture is the half-block view's: the same Fit places the image
in the same cells, so a cell maps to the same camera pixel (``CameraView._camera_at``)
and mouse drags and keys give the same box in camera pixels in either view.  The
picture is composed here at the terminal's pixel resolution, capped at the
camera's own (more would add bytes, not detail): the letterboxed frame with the
reference box red, the tracked box blue and the draft yellow drawn into it, and
handed to a textual-image widget that covers the view's content.

Composing and encoding a picture (PNG for Kitty, Sixel: 30-300 ms) runs in a
thread (lockctl.tui.widgets.image_widgets), one picture at a time, so the event loop only
writes it out; and after each one the view waits twice as long as it took before
the next, so the pictures never take more than a third of a core from the engine
(whose threads share the interpreter): they come at the camera rate on a small
terminal, slower on a big one.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

import cv2
import numpy as np
from textual import events
from textual.geometry import Size
from textual.message import Message
from textual.strip import Strip
from textual.timer import Timer

from lockctl.geometry import Box
from lockctl.tui.widgets.camera_view import CameraView
from lockctl.tui.widgets.halfblock import BACKGROUND_RGB, Fit
from lockctl.tui.widgets.image_widgets import PAYLOAD_KEY, encode_picture

BUSY_FACTOR = 2.0  # wait this many times the last encode before the next one
MAX_KITTY_CELLS = 297  # textual-image's row/column diacritics


def picture_rect(fit: Fit, cell: tuple[int, int], k: float = 1.0) -> tuple[int, int, int, int]:
    """The image's (x0, y0, x1, y1) in canvas pixels: the very cells the half-block view uses."""
    cw, ch = cell[0] * k, cell[1] * k
    x0, x1 = fit.off_x * cw, (fit.off_x + fit.img_w) * cw
    y0, y1 = fit.off_y / 2 * ch, (fit.off_y + fit.img_h) / 2 * ch  # half-block rows: 2 per cell
    return round(x0), round(y0), max(round(x1), round(x0) + 1), max(round(y1), round(y0) + 1)


def compose_picture(
    frame_bgr: np.ndarray,
    fit: Fit,
    cell: tuple[int, int],
    boxes: list[tuple[Box, tuple[int, int, int]]],
    *,
    cap: bool = True,
) -> np.ndarray:
    """The RGB canvas of the whole view: letterboxed frame and box outlines."""
    fh, fw = frame_bgr.shape[:2]
    k = 1.0
    if cap:
        x0, y0, x1, y1 = picture_rect(fit, cell)
        k = min(1.0, fw / (x1 - x0), fh / (y1 - y0))
    width = max(1, round(fit.cols * cell[0] * k))
    height = max(1, round(fit.rows * cell[1] * k))
    canvas = np.empty((height, width, 3), np.uint8)
    canvas[:] = BACKGROUND_RGB
    x0, y0, x1, y1 = picture_rect(fit, cell, k)
    x1, y1 = min(x1, width), min(y1, height)
    shrink = (x1 - x0) < fw
    small = cv2.resize(
        frame_bgr,
        (x1 - x0, y1 - y0),
        interpolation=cv2.INTER_AREA if shrink else cv2.INTER_LINEAR,
    )
    view = canvas[y0:y1, x0:x1]  # drawing on the view clips the outlines to the picture
    view[:] = small[:, :, ::-1]
    sx, sy = (x1 - x0) / fw, (y1 - y0) / fh
    thick = max(1, round(min(cell) * k / 5))
    for box, rgb in boxes:
        if not box.is_valid():
            continue
        p0 = (round(box.x * sx), round(box.y * sy))
        p1 = (round((box.x + box.w) * sx) - 1, round((box.y + box.h) * sy) - 1)
        for i in range(thick):  # grown inwards: the outline stays inside the box's cells
            cv2.rectangle(view, (p0[0] + i, p0[1] + i), (p1[0] - i, p1[1] - i), rgb, 1)
    return canvas


@dataclass
class PictureReady(Message):
    """A composed (and, where possible, encoded) picture from the view's thread."""

    image: Any
    seconds: float  # compose + encode, in the thread


class GraphicsCameraView(CameraView):
    """CameraView whose picture is a textual-image widget (Kitty or Sixel)."""

    def __init__(
        self,
        mode: str,
        image_class: Any,
        cell: tuple[int, int],
        *,
        id: str | None = None,
        classes: str | None = None,
    ) -> None:
        super().__init__(id=id, classes=classes)
        self.mode = mode
        self.cell = cell
        self.title_base = f"camera · {mode}"
        self.border_title = self.title_base
        self.image_view = image_class(id="camera-image")
        self.image_view.display = False
        self.pictures = 0  # pictures handed to textual-image (tests, bench)
        self.last_encode_s = 0.0
        self._next_ok = 0.0
        self._timer: Timer | None = None
        self._pending = False
        self._busy = False  # a picture is being made in the thread

    def compose(self) -> Any:
        yield self.image_view

    @property
    def settled(self) -> bool:
        """The latest picture is handed over and laid out, none being made or due."""
        view = self.image_view
        laid_out = all(c.is_mounted and c.size == view.size for c in view.children)
        return not (self._busy or self._pending) and laid_out and view.size == self.size

    @property
    def showing_picture(self) -> bool:
        if self._frame is None or self.message_lines:
            return False
        # textual-image's Kitty placements address at most 297 cells a side (it raises
        # beyond): a camera view that wide gets the half-blocks underneath instead
        return self.mode != "kitty" or max(self.size) <= MAX_KITTY_CELLS

    # ------------------------------------------------------------------ drawing
    def _invalidate(self) -> None:
        # no repaint under a picture: each one would make textual-image send the
        # current picture again (Sixel is re-sent whenever its cells are redrawn)
        self._strips = None
        self._update_subtitle()
        if not self.showing_picture:
            self.refresh()
        self._pending = True
        self._schedule()

    def on_resize(self, event: events.Resize) -> None:
        self._strips = None
        self._pending = True
        self._schedule()

    def _build(self, size: Size) -> list[Strip]:
        if self.showing_picture:  # the image widget covers the content: nothing under it
            return [Strip.blank(size.width)] * max(size.height, 0)
        return super()._build(size)

    def _schedule(self) -> None:
        if not self.is_mounted:
            return
        if not self.showing_picture:
            self.image_view.display = False
            self._pending = False
            return
        if self._busy or not self._pending:
            return  # the picture being made ends by scheduling again
        wait = self._next_ok - time.perf_counter()
        if wait <= 0:
            self._start_picture()
        elif self._timer is None:
            self._timer = self.set_timer(wait, self._timer_fired)

    def _timer_fired(self) -> None:
        self._timer = None
        self._schedule()

    def _start_picture(self) -> None:
        size = self.size
        if self._frame is None or size.width <= 0 or size.height <= 0:
            return
        self._pending = False
        self._busy = True
        fit = Fit.compute(size.width, size.height, *self.frame_size)
        # Kitty scales a smaller picture up itself; Sixel is drawn pixel for pixel
        job = (self._frame, fit, self.cell, self.overlay_boxes(), self.mode == "kitty")
        self.run_worker(lambda: self._make_picture(*job), thread=True, group="picture")

    def _make_picture(
        self,
        frame: np.ndarray,
        fit: Fit,
        cell: tuple[int, int],
        boxes: list[tuple[Box, tuple[int, int, int]]],
        cap: bool,
    ) -> None:
        """In a thread: compose and encode, so the event loop only writes the result."""
        from PIL import Image

        t0 = time.perf_counter()
        try:
            image = Image.fromarray(compose_picture(frame, fit, cell, boxes, cap=cap))
            payload = encode_picture(self.mode, image)
            if payload is not None:
                image.info[PAYLOAD_KEY] = payload
        except Exception:  # noqa: BLE001 - a bad picture is skipped, the view goes on
            image = None
        self.post_message(PictureReady(image, time.perf_counter() - t0))

    def on_picture_ready(self, message: PictureReady) -> None:
        message.stop()
        self._busy = False
        if message.image is not None and self.showing_picture:
            self.image_view.image = message.image
            self.image_view.display = True
            self.pictures += 1
        # pace by the thread's work and whatever textual-image still did on the loop
        on_loop = getattr(self.image_view, "encode_s", 0.0)
        self.image_view.encode_s = 0.0  # counted once
        self.last_encode_s = max(message.seconds, on_loop)
        self._next_ok = time.perf_counter() + BUSY_FACTOR * self.last_encode_s
        self._schedule()


def make_camera_view(mode: str, cell: tuple[int, int], *, id: str | None = None) -> CameraView:
    """The camera view for a graphics mode (kitty, sixel or halfblock)."""
    if mode == "halfblock":
        return CameraView(id=id)
    from lockctl.tui.widgets.image_widgets import image_widget_class

    return GraphicsCameraView(mode, image_widget_class(mode, cell), cell, id=id)
