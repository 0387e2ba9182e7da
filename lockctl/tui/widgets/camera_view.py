"""The camera view: the live frame in half-block cells, with the boxes of the lock.

The reference box is red and the tracked box blue, as in the paper's figures; the
box being drawn is yellow.  Boxes are kept in camera pixels, so resizing the
terminal never moves them; only the drawing is refitted.  The operator draws the
reference box by dragging with the mouse, or with the keyboard: ``c`` puts a box
in the centre, arrows move it, shift+arrows and ``+``/``-`` size it, ``enter``
locks on it, ``escape`` drops it.
"""

from __future__ import annotations

import numpy as np
from rich.style import Style
from textual import events
from textual.binding import Binding
from textual.geometry import Size
from textual.strip import Strip
from textual.widget import Widget

from lockctl.geometry import Box
from lockctl.tui.messages import BoxConfirmed, DraftChanged, FrameReady
from lockctl.tui.widgets import halfblock
from lockctl.tui.widgets.halfblock import DRAFT_RGB, REF_RGB, TRACK_RGB, Fit

MIN_BOX = 8.0  # camera pixels: smaller boxes are refused before any tracker sees them
KEY_STEP_DIVISOR = 80  # keyboard step = frame width / this


class CameraView(Widget, can_focus=True):
    """Draws frames given by :meth:`show_frame` (or FrameReady messages) and the boxes."""

    BINDINGS = [
        Binding("c", "centre_box", "Box", show=False, tooltip="a box in the centre of the view"),
        Binding("enter", "confirm", "Lock", tooltip="lock on the drawn box"),
        Binding("escape", "clear_box", "Clear", show=False),
        Binding("up", "move(0,-1)", "Move", show=False),
        Binding("down", "move(0,1)", "Move", show=False),
        Binding("left", "move(-1,0)", "Move", show=False),
        Binding("right", "move(1,0)", "Move", show=False),
        Binding("shift+up", "resize(0,-1)", "Size", show=False),
        Binding("shift+down", "resize(0,1)", "Size", show=False),
        Binding("shift+left", "resize(-1,0)", "Size", show=False),
        Binding("shift+right", "resize(1,0)", "Size", show=False),
        Binding("plus,equals_sign", "grow(1)", "Grow", show=False),
        Binding("minus,underscore", "grow(-1)", "Shrink", show=False),
    ]

    def __init__(self, *, id: str | None = None, classes: str | None = None) -> None:
        super().__init__(id=id, classes=classes)
        self.frame_size: tuple[int, int] = (640, 480)
        self.frame_seq: int = -1
        self.ref_box: Box | None = None
        self.track_box: Box | None = None
        self.draft: Box | None = None
        self.editable = True
        self.message_lines: list[str] = ["waiting for video..."]
        self._frame: np.ndarray | None = None
        self._small: np.ndarray | None = None
        self._small_for: tuple[int, int, int] | None = None  # (cols, rows, seq)
        self._strips: list[Strip] | None = None
        self._drag_from: tuple[float, float] | None = None
        self._draft_before: Box | None = None
        self.title_base = "camera"
        self.border_title = self.title_base

    # ------------------------------------------------------------------ data in
    def show_frame(self, seq: int, frame_bgr: np.ndarray) -> None:
        """A new camera frame (BGR, camera pixels)."""
        self._frame = frame_bgr
        self.frame_seq = seq
        h, w = frame_bgr.shape[:2]
        if (w, h) != self.frame_size:
            self.frame_size = (w, h)
        self.message_lines = []
        self._invalidate()

    def on_frame_ready(self, message: FrameReady) -> None:
        message.stop()
        self.show_frame(message.seq, message.frame_bgr)

    def set_boxes(self, ref_box: Box | None, track_box: Box | None) -> None:
        if (ref_box, track_box) != (self.ref_box, self.track_box):
            self.ref_box, self.track_box = ref_box, track_box
            self._invalidate()

    def set_video_counters(self, counters: dict[str, int] | None) -> None:
        """The link's health in the title: RTP packets lost and frames damaged."""
        title = self.title_base
        if counters:
            got, lost = int(counters.get("received", 0)), int(counters.get("lost", 0))
            share = 100.0 * lost / (got + lost) if got + lost else 0.0
            title += f" · lost {lost} ({share:.1f}%) · dmg {int(counters.get('damaged_units', 0))}"
        if title != self.border_title:
            self.border_title = title

    def set_message(self, *lines: str) -> None:
        """Text shown instead of the picture (no video yet, video lost)."""
        self.message_lines = list(lines)
        self._invalidate()

    @property
    def fit(self) -> Fit:
        size = self.size
        return Fit.compute(size.width, size.height, *self.frame_size)

    # ------------------------------------------------------------------ drawing
    def _invalidate(self) -> None:
        self._strips = None
        self._update_subtitle()
        self.refresh()

    def on_resize(self, event: events.Resize) -> None:
        self._strips = None

    def _build(self, size: Size) -> list[Strip]:
        cols, rows = size.width, size.height
        if cols <= 0 or rows <= 0:
            return []
        if self._frame is None or self.message_lines:
            style = Style(color="grey70", bold=True)
            return halfblock.text_strips(self.message_lines or [""], cols, rows, style)
        fit = Fit.compute(cols, rows, *self.frame_size)
        key = (cols, rows, self.frame_seq)
        if self._small is None or self._small_for != key:
            self._small = halfblock.resize_for(self._frame, fit)
            self._small_for = key
        return halfblock.to_strips(halfblock.compose(self._small, fit, self.overlay_boxes()))

    def overlay_boxes(self) -> list[tuple[Box, tuple[int, int, int]]]:
        """The boxes to draw, in camera pixels, with their colours (every view draws these)."""
        boxes: list[tuple[Box, tuple[int, int, int]]] = []
        if self.ref_box is not None:
            boxes.append((self.ref_box, REF_RGB))
        if self.track_box is not None:
            boxes.append((self.track_box, TRACK_RGB))
        if self.draft is not None:
            boxes.append((self.draft, DRAFT_RGB))
        return boxes

    def render_line(self, y: int) -> Strip:
        if self._strips is None or len(self._strips) != self.size.height:
            self._strips = self._build(self.size)
        if 0 <= y < len(self._strips):
            return self._strips[y]
        return Strip.blank(self.size.width)

    def _update_subtitle(self) -> None:
        w, h = self.frame_size
        box = self.draft or self.ref_box
        where = ""
        if box is not None:
            kind = "draft" if self.draft is not None else "ref"
            where = f" · {kind} {box.w:.0f}x{box.h:.0f} @ {box.x:.0f},{box.y:.0f}"
        subtitle = f"{w}x{h}{where}"
        if subtitle != self.border_subtitle:  # setting it repaints the whole view
            self.border_subtitle = subtitle

    # ------------------------------------------------------------------ editing
    def _set_draft(self, box: Box | None) -> None:
        if box is not None:
            box = self._clamp(box)
        self.draft = box
        self.post_message(DraftChanged(box))
        self._invalidate()

    def _clamp(self, box: Box) -> Box:
        fw, fh = self.frame_size
        w = min(max(box.w, MIN_BOX), float(fw))
        h = min(max(box.h, MIN_BOX), float(fh))
        x = min(max(box.x, 0.0), fw - w)
        y = min(max(box.y, 0.0), fh - h)
        return Box(x, y, w, h)

    @property
    def step(self) -> float:
        """Keyboard step in camera pixels: 1/80 of the frame width (8 px at 640).

        Fixed in camera pixels, not in cells, so the same keys give the same box
        whatever the terminal size (the operator can count presses).
        """
        return max(1.0, round(self.frame_size[0] / KEY_STEP_DIVISOR))

    def action_centre_box(self) -> None:
        if not self.editable:
            return
        fw, fh = self.frame_size
        w, h = float(round(fw / 4)), float(round(fh / 4))
        self._set_draft(Box((fw - w) / 2, (fh - h) / 2, w, h))

    def _ensure_draft(self) -> Box | None:
        if not self.editable:
            return None
        if self.draft is None:
            self.action_centre_box()
        return self.draft

    def action_move(self, dx: int, dy: int) -> None:
        box = self._ensure_draft()
        if box is not None:
            s = self.step
            self._set_draft(Box(box.x + dx * s, box.y + dy * s, box.w, box.h))

    def action_resize(self, dw: int, dh: int) -> None:
        box = self._ensure_draft()
        if box is not None:
            s = self.step
            self._set_draft(
                Box(box.x - dw * s / 2, box.y - dh * s / 2, box.w + dw * s, box.h + dh * s)
            )

    def action_grow(self, sign: int) -> None:
        box = self._ensure_draft()
        if box is not None:
            f = 1.1 if sign > 0 else 1 / 1.1
            w, h = box.w * f, box.h * f
            self._set_draft(Box(box.cx - w / 2, box.cy - h / 2, w, h))

    def action_clear_box(self) -> None:
        if self.draft is not None:
            self._set_draft(None)

    def action_confirm(self) -> None:
        if self.draft is None:
            self.notify("Draw a box first: drag with the mouse, or press c", severity="warning")
            return
        self.post_message(BoxConfirmed(self.draft))

    # ------------------------------------------------------------------ mouse
    def _camera_at(self, event: events.MouseEvent, *, inside: bool) -> tuple[float, float] | None:
        """Camera pixel under the pointer (None outside the content when ``inside``).

        From the screen position, not the event's offset: an event bubbled up from a
        child (the graphics view's image widget) has offsets relative to the child.
        """
        region = self.content_region
        x, y = event.screen_offset - region.offset
        if inside and not (0 <= x < region.width and 0 <= y < region.height):
            return None
        return self.fit.cell_to_camera(x, y)

    def on_mouse_down(self, event: events.MouseDown) -> None:
        if event.button != 1 or not self.editable or self._frame is None:
            return
        point = self._camera_at(event, inside=True)
        if point is None:
            return
        self.focus()
        self._drag_from = point
        self._draft_before = self.draft
        self.capture_mouse()

    def on_mouse_move(self, event: events.MouseMove) -> None:
        if self._drag_from is None:
            return
        point = self._camera_at(event, inside=False)
        if point is None:
            return
        (x0, y0), (x1, y1) = self._drag_from, point
        box = Box(min(x0, x1), min(y0, y1), abs(x1 - x0), abs(y1 - y0))
        if box.w >= 2 and box.h >= 2:
            self._set_draft(box)

    def on_mouse_up(self, event: events.MouseUp) -> None:
        if self._drag_from is None:
            return
        start, self._drag_from = self._drag_from, None
        self.release_mouse()
        point = self._camera_at(event, inside=False)
        if point is None:
            return
        if abs(point[0] - start[0]) < MIN_BOX and abs(point[1] - start[1]) < MIN_BOX:
            # a click, not a drag: move the earlier draft (if any) to centre on it
            box = self._draft_before
            if box is not None:
                self._set_draft(Box(point[0] - box.w / 2, point[1] - box.h / 2, box.w, box.h))
