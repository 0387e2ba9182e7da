"""Drawing the reference box: by mouse and by keys, in camera pixels, at two terminal sizes."""

from __future__ import annotations

import numpy as np
import pytest

from lockctl.geometry import Box
from lockctl.tui.app import make_app
from lockctl.tui.widgets import halfblock
from lockctl.tui.widgets.halfblock import REF_RGB, TRACK_RGB, Fit
from tests.support.fake_engine import FakeEngine
from tests.support.tui_helpers import ready
from tests.support.wait import wait_until_async

SIZES = [(80, 24), (160, 48)]


def fast_app(engine: FakeEngine):
    return make_app(engine.config, engine=engine, camera_fps=50.0, poll_hz=50.0)


@pytest.mark.parametrize("size", SIZES)
async def test_keyboard_box_is_the_same_camera_box_at_every_size(
    engine: FakeEngine, size: tuple[int, int]
) -> None:
    app = fast_app(engine)
    async with app.run_test(size=size) as pilot:
        await ready(pilot, engine)
        keys = ["c"] + ["right"] * 3 + ["down"] * 2 + ["shift+right"] * 4 + ["shift+down"] * 2
        await pilot.press(*keys, "plus", "enter")
        await wait_until_async(pilot, lambda: engine.called("start_lock"), what="start_lock")
    # by hand: centre box 160x120 at (240, 180); a key step is 640/80 = 8 px;
    # moves -> (264, 196); shift+right x4 -> w 192, x 248; shift+down x2 -> h 136, y 188;
    # plus grows 10% about the centre (344, 256)
    w, h = 192 * 1.1, 136 * 1.1
    expected = (344 - w / 2, 256 - h / 2, w, h)
    (box,) = engine.called("start_lock")[0]
    assert isinstance(box, Box)
    assert box == pytest.approx(expected)


async def test_keyboard_box_is_clamped_inside_the_frame(engine: FakeEngine) -> None:
    app = fast_app(engine)
    async with app.run_test(size=(80, 24)) as pilot:
        await ready(pilot, engine)
        await pilot.press("c", "left", "up")
        # far past the corner at once: the very action the arrow keys run, 40 steps each way
        await app.main.camera.run_action("move(-40,-40)")
        await pilot.press("enter")
        await wait_until_async(pilot, lambda: engine.called("start_lock"), what="start_lock")
    (box,) = engine.called("start_lock")[0]
    assert box == pytest.approx((0.0, 0.0, 160.0, 120.0))


def _cell(app, fx: float, fy: float) -> tuple[int, int]:
    """Screen cell over the image point at fractions (fx, fy) of the frame."""
    camera = app.main.camera
    fit = camera.fit
    region = camera.content_region
    col = fit.off_x + int(fx * fit.img_w)
    row = (fit.off_y + int(fy * fit.img_h)) // 2
    return region.x + col, region.y + row


@pytest.mark.parametrize("size", SIZES)
async def test_mouse_drag_gives_the_camera_box_under_the_pointer(
    engine: FakeEngine, size: tuple[int, int]
) -> None:
    app = fast_app(engine)
    async with app.run_test(size=size) as pilot:
        await ready(pilot, engine)
        start, end = _cell(app, 0.25, 0.25), _cell(app, 0.75, 0.625)
        await pilot.mouse_down(offset=start)
        await pilot.hover(offset=((start[0] + end[0]) // 2, (start[1] + end[1]) // 2))
        await pilot.hover(offset=end)
        await pilot.mouse_up(offset=end)
        camera = app.main.camera
        await wait_until_async(pilot, lambda: camera.draft is not None, what="draft box")
        fit = camera.fit
        drawn = camera.draft
        await pilot.press("enter")
        await wait_until_async(pilot, lambda: engine.called("start_lock"), what="start_lock")
    # one terminal cell covers 640/img_w camera pixels across and 960/img_h down
    tol_x, tol_y = 640 / fit.img_w, 2 * 480 / fit.img_h
    assert drawn is not None
    assert abs(drawn.x - 160) <= tol_x and abs(drawn.y - 120) <= tol_y
    assert abs(drawn.w - 320) <= tol_x and abs(drawn.h - 180) <= tol_y
    assert engine.called("start_lock")[0] == (drawn,)


async def test_box_survives_a_terminal_resize(engine: FakeEngine) -> None:
    app = fast_app(engine)
    async with app.run_test(size=(80, 24)) as pilot:
        await ready(pilot, engine)
        await pilot.press("c", "right", "shift+down")
        camera = app.main.camera
        before = camera.draft
        await pilot.resize_terminal(160, 48)
        await wait_until_async(pilot, lambda: camera.size.width > 100, what="resize")
        assert camera.draft == before
        assert before == pytest.approx((248.0, 176.0, 160.0, 128.0))


def test_overlay_draws_the_boxes_at_their_camera_pixels() -> None:
    fit = Fit.compute(40, 15, 640, 480)  # scale 1/16: a 40x30 image
    frame = np.zeros((fit.img_h, fit.img_w, 3), np.uint8)
    ref, cur = Box(160, 160, 320, 160), Box(0, 0, 64, 64)
    grid = halfblock.compose(frame, fit, [(ref, REF_RGB), (cur, TRACK_RGB)])
    # the reference box spans grid columns 10..29 and rows 10..19 (camera px / 16)
    assert tuple(grid[10, fit.off_x + 10]) == REF_RGB
    assert tuple(grid[19, fit.off_x + 29]) == REF_RGB
    assert tuple(grid[15, fit.off_x + 20]) == (0, 0, 0)  # inside is the picture
    assert tuple(grid[0, fit.off_x + 0]) == TRACK_RGB
    assert tuple(grid[3, fit.off_x + 3]) == TRACK_RGB
    strips = halfblock.to_strips(grid)
    assert len(strips) == 15 and all(s.cell_length == 40 for s in strips)


def test_cells_map_back_to_camera_pixels() -> None:
    for cols, rows in [(42, 15), (122, 39), (30, 40)]:
        fit = Fit.compute(cols, rows, 640, 480)
        assert fit.img_w <= cols and fit.img_h <= 2 * rows
        x, y = fit.cell_to_camera(fit.off_x, fit.off_y // 2)
        assert x <= 640 / fit.img_w and y <= 2 * 480 / fit.img_h
        x, y = fit.cell_to_camera(fit.off_x + fit.img_w - 1, (fit.off_y + fit.img_h) // 2 - 1)
        assert 640 - x <= 640 / fit.img_w and 480 - y <= 2 * 480 / fit.img_h
