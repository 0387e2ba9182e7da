"""textual-image's Kitty and Sixel widgets, fed pictures encoded off the event loop.

textual-image encodes inside ``render`` (PNG for Kitty, Sixel), i.e. on Textual's
event loop: 30-300 ms a picture here, which a key or the e-stop would wait behind.
So the camera view composes and encodes each picture in a thread
(:func:`encode_picture`) and hangs the result on the PIL image (``info``); the
widgets below write that payload where textual-image would encode, and encode as
textual-image does when there is none (or when only part of a Sixel picture is
visible).  Everything else (placement, cleanup, Sixel cursor handling) stays
textual-image's.  Where its internals differ from 0.12's the plain widgets are
used, encoding on the loop as before.

The Kitty picture is sent at its own size (the view caps it at the camera's
resolution; Kitty scales it to the cells), not upscaled to the cells' pixels.
"""

from __future__ import annotations

import base64
import contextlib
import io
import sys
import time
from collections.abc import Iterator
from typing import Any

from lockctl.errors import LockctlError

PAYLOAD_KEY = "rovlock.payload"  # PIL info key: the picture already encoded


def encode_picture(mode: str, image: Any) -> str | None:
    """The picture encoded for ``mode`` as textual-image would send it (None: cannot)."""
    if mode == "kitty":
        buf = io.BytesIO()
        image.save(buf, format="png", compress_level=2)  # textual-image's own setting
        return base64.b64encode(buf.getvalue()).decode("ascii")
    if mode == "sixel":
        try:
            from textual_image._sixel import image_to_sixels
        except ImportError:
            return None
        return str(image_to_sixels(image))
    return None


@contextlib.contextmanager
def _no_import_queries() -> Iterator[None]:
    """Import textual-image without its import-time terminal queries.

    textual_image.renderable asks the terminal (0.1 s waits) when sys.__stdout__
    is a tty; lockctl.tui.graphics has asked already, and asking again could leave
    a late reply in the keyboard input.  With a stand-in stdout it picks nothing,
    which we never use: the view names its protocol class itself.
    """
    real = sys.__stdout__
    sys.__stdout__ = io.StringIO()  # type: ignore[misc, assignment]
    try:
        yield
    finally:
        sys.__stdout__ = real  # type: ignore[misc]


def image_widget_class(mode: str, cell: tuple[int, int]) -> Any:
    """The widget class for ``mode`` (kitty or sixel), textual-image's cell size set first."""
    from textual_image._terminal import CellSize, get_cell_size

    # the cache get_cell_size() fills on its first call: filled here, it never queries
    setattr(get_cell_size, "_result", CellSize(*cell))  # noqa: B010
    with _no_import_queries():
        from textual_image.widget import SixelImage, TGPImage
    if mode == "kitty":
        return _kitty_class(TGPImage)
    if mode == "sixel":
        return _sixel_class(SixelImage)
    raise LockctlError(f"no image widget for graphics mode {mode!r}")


def _payload(image: Any) -> str | None:
    info = getattr(image, "info", None)
    return info.get(PAYLOAD_KEY) if isinstance(info, dict) else None


def _kitty_class(fallback: Any) -> Any:
    from textual_image.renderable import tgp
    from textual_image.widget._base import Image as BaseImage

    needed = ("_send_image_to_terminal", "_image_id_counter")
    if not all(hasattr(tgp.Image, n) for n in needed) or not hasattr(tgp, "_send_tgp_message"):
        return fallback

    class PreencodedTGP(tgp.Image):  # type: ignore[misc, valid-type]
        def __init__(self, image: Any, width: Any = None, height: Any = None) -> None:
            super().__init__(image, width, height)
            self.payload = _payload(image)

        def _send_image_to_terminal(self, width: int, height: int) -> None:
            data = self.payload
            if data is None:
                own = self._image_data
                super()._send_image_to_terminal(min(width, own.width), min(height, own.height))
                return
            # textual-image's transmission, with the PNG made in the view's thread
            self.terminal_image_id = next(tgp.Image._image_id_counter)
            while data:
                chunk, data = data[:4096], data[4096:]
                tgp._send_tgp_message(
                    i=self.terminal_image_id, m=1 if data else 0, f=100, payload=chunk, q=2
                )

    class PreencodedTGPImage(BaseImage, Renderable=PreencodedTGP):  # type: ignore[misc, valid-type]
        encode_s = 0.0

    return PreencodedTGPImage


def _sixel_class(fallback: Any) -> Any:
    try:
        from textual.geometry import Region
        from textual_image.widget.sixel import _ImageSixelImpl
    except ImportError:
        return fallback
    if not hasattr(_ImageSixelImpl, "_image_to_sixels"):
        return fallback

    class PreencodedSixelImpl(_ImageSixelImpl):  # type: ignore[misc, valid-type]
        _crop: Any = None

        def render_lines(self, crop: Any) -> Any:
            self._crop = crop
            return super().render_lines(crop)

        def _image_to_sixels(self, image: Any, *args: Any, **kwargs: Any) -> str:
            payload = _payload(self.image)
            whole = Region(0, 0, self.size.width, self.size.height)
            if payload is not None and self._crop == whole and image.size == self.image.size:  # type: ignore[union-attr]
                return payload
            t0 = time.perf_counter()  # partly covered, or no payload: encode here
            data: str = super()._image_to_sixels(image, *args, **kwargs)
            if self.parent is not None:
                self.parent.encode_s = time.perf_counter() - t0  # type: ignore[attr-defined]
            return data

    class PreencodedSixelImage(fallback, Renderable=fallback._Renderable):  # type: ignore[misc, valid-type, call-arg]
        encode_s = 0.0  # the last encoding done on the event loop (the view paces by it)

        def compose(self) -> Any:
            yield PreencodedSixelImpl(self.image, self._sixel_options)

    return PreencodedSixelImage
