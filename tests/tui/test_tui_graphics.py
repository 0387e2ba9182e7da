"""The camera view through Kitty / Sixel (textual-image), against the half-block view.

Pilot runs of the app with each mode forced: the chosen protocol is the one that
draws (Kitty escapes written, Sixel data rendered), half-blocks forced are the
half-block view exactly as before, a mouse drag over the graphics picture gives
the very camera-pixel box it gives over the half-blocks at two terminal sizes,
and ``auto`` in the headless test terminal falls back to half-blocks.
"""

from __future__ import annotations

import base64
import io
import re
import struct
import sys
from typing import Any

import numpy as np
import pytest

from lockctl.geometry import Box
from lockctl.tui.app import make_app
from lockctl.tui.widgets import halfblock
from lockctl.tui.widgets.camera_view import CameraView
from lockctl.tui.widgets.graphics_view import GraphicsCameraView, compose_picture, picture_rect
from lockctl.tui.widgets.halfblock import DRAFT_RGB, REF_RGB, TRACK_RGB, Fit
from lockctl.tui.widgets.image_widgets import PAYLOAD_KEY
from tests.support.fake_engine import FakeEngine
from tests.support.tui_helpers import ready
from tests.support.wait import wait_until_async

SIZES = [(80, 24), (160, 48)]


@pytest.fixture
def tty_out(monkeypatch: pytest.MonkeyPatch) -> io.StringIO:
    """textual-image writes Kitty escapes straight to sys.__stdout__: catch them here."""
    out = io.StringIO()
    monkeypatch.setattr(sys, "__stdout__", out)
    return out


def app_for(engine: FakeEngine, graphics: str) -> Any:
    return make_app(engine.config, engine=engine, graphics=graphics, camera_fps=50.0, poll_hz=50.0)


def kitty_pngs(written: str) -> list[bytes]:
    """The PNG images a stream of Kitty graphics commands transmitted."""
    pngs, chunks = [], []
    for keys, payload in re.findall(r"\x1b_G([^;\x1b]*);?([^\x1b]*)\x1b\\", written):
        if "f=100" in keys or chunks:
            chunks.append(payload)
            if "m=0" in keys:
                pngs.append(base64.b64decode("".join(chunks)))
                chunks = []
    return pngs


def png_size(png: bytes) -> tuple[int, int]:
    assert png[:8] == b"\x89PNG\r\n\x1a\n"
    return struct.unpack(">II", png[16:24])


async def test_kitty_forced_draws_through_the_kitty_protocol(
    engine: FakeEngine, tty_out: io.StringIO
) -> None:
    from textual_image.widget import TGPImage
    from textual_image.widget._base import Image as BaseImage

    app = app_for(engine, "kitty")
    async with app.run_test(size=(80, 24)) as pilot:
        await ready(pilot, engine)
        camera = app.main.camera
        assert app.graphics.mode == "kitty" and isinstance(camera, GraphicsCameraView)
        assert isinstance(camera.image_view, BaseImage)
        assert camera.image_view._Renderable.__mro__[1] is TGPImage._Renderable
        await wait_until_async(pilot, lambda: camera.last_encode_s > 0, what="picture on screen")
        assert camera.border_title == "camera · kitty"
        # shown by the handler that counts the picture; laid out on the next refresh
        await wait_until_async(
            pilot,
            lambda: camera.image_view.region == camera.content_region,
            what="the picture in the camera's cells",
        )
        payload = camera.image_view.image.info[PAYLOAD_KEY]  # the PNG made in the thread
    written = tty_out.getvalue()
    assert payload[:4096] in written
    assert "a=p" in written  # the placement that puts the picture in the cells
    pngs = kitty_pngs(written)
    assert pngs
    # 42x15 cells of 10x20 px hold a 420x315 px picture: under the camera's 640x480, not capped
    w, h = png_size(pngs[0])
    assert (w, h) == (42 * 10, 15 * 20)


async def test_sixel_forced_draws_sixels(engine: FakeEngine, tty_out: io.StringIO) -> None:
    from textual.geometry import Region
    from textual_image.widget import SixelImage

    app = app_for(engine, "sixel")
    async with app.run_test(size=(80, 24)) as pilot:
        await ready(pilot, engine)
        camera = app.main.camera
        assert app.graphics.mode == "sixel" and isinstance(camera.image_view, SixelImage)
        await wait_until_async(
            pilot, lambda: camera.pictures > 0 and camera.settled, what="picture"
        )
        await pilot.pause()
        (impl,) = camera.image_view.children
        size = impl.size
        lines = impl.render_lines(Region(0, 0, size.width, size.height))
        text = "".join(seg.text for seg in lines[-1])
        # encoded in the view's thread: the event loop only wrote it out
        assert camera.image_view.encode_s == 0.0
        assert text.count(camera.image_view.image.info[PAYLOAD_KEY]) == 1
    assert re.search(r"\x1bP[\d;]*q", text) and text.count("\x1b\\") >= 1
    assert tty_out.getvalue() == ""  # Sixel goes through Textual's output, not around it


async def test_halfblock_forced_is_the_half_block_view_unchanged(
    engine: FakeEngine, tty_out: io.StringIO
) -> None:
    shots = []
    for graphics in ("halfblock", None):
        eng = FakeEngine(engine.config)
        app = (
            app_for(eng, graphics)
            if graphics
            else make_app(eng.config, engine=eng, camera_fps=50.0, poll_hz=50.0)
        )
        async with app.run_test(size=(80, 24)) as pilot:
            await ready(pilot, eng)
            await pilot.press("c", "right")
            camera = app.main.camera
            assert type(camera) is CameraView and not camera.children
            assert camera.border_title == "camera"
            shots.append(app.export_screenshot())
    assert shots[0] == shots[1]
    assert tty_out.getvalue() == ""  # no graphics escapes


async def test_auto_falls_back_to_half_blocks_in_the_headless_terminal(
    engine: FakeEngine, tty_out: io.StringIO
) -> None:
    app = app_for(engine, "auto")
    async with app.run_test(size=(80, 24)) as pilot:
        await ready(pilot, engine)
        assert app.graphics.mode == "halfblock"
        assert type(app.main.camera) is CameraView
    assert tty_out.getvalue() == ""  # nothing asked, nothing drawn around Textual


@pytest.mark.parametrize("graphics", ["kitty", "sixel"])
async def test_graphics_picture_follows_a_terminal_resize(
    engine: FakeEngine, tty_out: io.StringIO, graphics: str
) -> None:
    app = app_for(engine, graphics)
    async with app.run_test(size=(80, 24)) as pilot:
        await ready(pilot, engine)
        await pilot.press("c")
        camera = app.main.camera
        await wait_until_async(
            pilot, lambda: camera.pictures > 0 and camera.settled, what="picture"
        )
        small = camera.image_view.image.size
        box = camera.draft
        await pilot.resize_terminal(160, 48)

        def refitted() -> bool:
            size = camera.size
            fit = Fit.compute(size.width, size.height, 640, 480)
            want = compose_picture(
                np.zeros((480, 640, 3), np.uint8), fit, (10, 20), [], cap=graphics == "kitty"
            ).shape
            return camera.image_view.image.size == (want[1], want[0])

        def laid_out() -> bool:  # the refitted picture fills the cells on the next refresh
            return camera.image_view.region == camera.content_region

        await wait_until_async(
            pilot, lambda: camera.size.width > 100 and refitted() and laid_out(), what="refit"
        )
        assert camera.image_view.image.size != small
        assert camera.draft == box  # kept in camera pixels


def _cell(app: Any, fx: float, fy: float) -> tuple[int, int]:
    """Screen cell over the image point at fractions (fx, fy) of the frame."""
    camera = app.main.camera
    fit, region = camera.fit, camera.content_region
    col = fit.off_x + int(fx * fit.img_w)
    row = (fit.off_y + int(fy * fit.img_h)) // 2
    return region.x + col, region.y + row


async def _drag(engine: FakeEngine, graphics: str, size: tuple[int, int]) -> tuple[Box, Box, Any]:
    """Drag over the picture, then one key step: (dragged box, box after a key, widget hit)."""
    app = app_for(engine, graphics)
    async with app.run_test(size=size) as pilot:
        await ready(pilot, engine)
        camera = app.main.camera
        if graphics != "halfblock":
            await wait_until_async(
                pilot, lambda: camera.pictures > 0 and camera.settled, what="picture"
            )
            await pilot.pause()
        start, end = _cell(app, 0.2, 0.3), _cell(app, 0.7, 0.8)
        hit, _ = app.screen.get_widget_at(*start)
        await pilot.mouse_down(offset=start)
        await pilot.hover(offset=((start[0] + end[0]) // 2, (start[1] + end[1]) // 2))
        await pilot.hover(offset=end)
        await pilot.mouse_up(offset=end)
        await wait_until_async(pilot, lambda: camera.draft is not None, what="draft box")
        dragged = camera.draft
        await pilot.press("right", "shift+down")
        return dragged, camera.draft, hit


#: the half-block view's drag per terminal size, the reference both graphics modes are
#: compared with: the same FakeEngine picture and the same drag give the same boxes, so it
#: is run once per size (per test process) instead of once per graphics mode
_HALF_BLOCK: dict[tuple[int, int], tuple[Box, Box, bool]] = {}


async def _half_block_drag(engine: FakeEngine, size: tuple[int, int]) -> tuple[Box, Box, bool]:
    if size not in _HALF_BLOCK:
        dragged, keyed, hit = await _drag(FakeEngine(engine.config), "halfblock", size)
        _HALF_BLOCK[size] = (dragged, keyed, isinstance(hit, CameraView))
    return _HALF_BLOCK[size]


@pytest.mark.parametrize("graphics", ["kitty", "sixel"])
@pytest.mark.parametrize("size", SIZES)
async def test_graphics_drag_gives_the_half_block_views_camera_box(
    engine: FakeEngine, tty_out: io.StringIO, graphics: str, size: tuple[int, int]
) -> None:
    dragged, keyed, hit = await _drag(engine, graphics, size)
    half_dragged, half_keyed, half_hit_view = await _half_block_drag(engine, size)
    assert half_hit_view  # the half-block view itself took the press
    # the press landed on textual-image's widget and reached the view through it
    assert not isinstance(hit, CameraView)
    assert dragged == half_dragged and keyed == half_keyed
    assert dragged.w > 200 and dragged.h > 150  # a real drag: half the frame across


def test_picture_puts_the_boxes_in_the_half_block_views_cells() -> None:
    fit = Fit.compute(40, 15, 640, 480)  # 40x30 half-block pixels, 400x300 px at 10x20
    frame = np.zeros((480, 640, 3), np.uint8)
    ref, cur, draft = Box(160, 160, 320, 160), Box(0, 0, 64, 64), Box(480, 320, 96, 96)
    boxes = [(ref, REF_RGB), (cur, TRACK_RGB), (draft, DRAFT_RGB)]
    canvas = compose_picture(frame, fit, (10, 20), boxes)
    grid = halfblock.compose(frame[::16, ::16, ::-1], fit, boxes)
    assert canvas.shape == (300, 400, 3)
    for rgb in (REF_RGB, TRACK_RGB, DRAFT_RGB):
        ys, xs = np.nonzero(np.all(canvas == rgb, axis=2))
        gy, gx = np.nonzero(np.all(grid == rgb, axis=2))
        # the outline covers the same terminal cells in both pictures
        assert (xs.min() // 10, ys.min() // 20) == (gx.min(), gy.min() // 2)
        assert (xs.max() // 10, ys.max() // 20) == (gx.max(), gy.max() // 2)
    assert tuple(canvas[150, 200]) == (0, 0, 0)  # inside the reference box: the picture


def test_picture_is_capped_at_the_camera_resolution() -> None:
    fit = Fit.compute(122, 45, 640, 480)  # a big terminal: 1200x900 px of cells
    canvas = compose_picture(np.zeros((480, 640, 3), np.uint8), fit, (10, 20), [])
    k = canvas.shape[1] / (122 * 10)
    x0, y0, x1, y1 = picture_rect(fit, (10, 20), k)
    assert abs((x1 - x0) - 640) <= 1 or abs((y1 - y0) - 480) <= 1
    assert x1 - x0 <= 641 and y1 - y0 <= 481
    # the same letterbox, only scaled: the picture sits in the same cells
    assert canvas.shape[0] == pytest.approx(45 * 20 * k, abs=1)


async def test_kitty_too_wide_for_placements_falls_back_to_half_blocks(
    engine: FakeEngine, tty_out: io.StringIO
) -> None:
    app = app_for(engine, "kitty")
    async with app.run_test(size=(340, 40)) as pilot:  # camera content 302 cells wide
        await ready(pilot, engine)
        camera = app.main.camera
        await pilot.press("c")
        await pilot.pause(0.1)
        assert camera.size.width > 297 and not camera.image_view.display
        assert camera.pictures == 0
        line = camera.render_line(camera.size.height // 2)
        assert "▀" in line.text  # the half-block picture, not a blank
    assert "\x1b_G" not in tty_out.getvalue()
