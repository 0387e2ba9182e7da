"""Which picture the camera view uses: a terminal graphics protocol, or half-blocks.

``--graphics auto`` asks the terminal what it supports, the way textual-image does
(the Kitty graphics protocol query ``a=q`` with a 1x1 image, and the primary device
attributes, whose ``4`` means Sixel; Sixel first when both, as textual-image
prefers), before Textual starts reading the keyboard.  Unlike textual-image's
fixed 0.1 s waits, the queries are followed by a device-attributes request that
every terminal answers, in order: once that answer is in, everything the terminal
will say has been read, so a slow SSH link neither makes us guess too early nor
leaves a late reply to arrive as keystrokes (``...4;22c`` would press ``c``).
A terminal that answers nothing within a second gets half-blocks, and its input
is flushed.  Inside tmux or screen nothing is asked (the multiplexer answers for
itself and redraws panes from its own cell grid, which holds no images) and the
view is half-blocks; ``--graphics kitty|sixel`` forces a protocol anyway.

The cell size in pixels (needed to size the image) comes from the window-size
ioctl or, failing that, from the ``CSI 16 t`` reply read in the same round trip;
lockctl.tui.widgets.image_widgets hands it to textual-image, which then never queries the
terminal itself.
"""

from __future__ import annotations

import os
import re
import sys
import time
from collections.abc import Mapping
from typing import NamedTuple

from lockctl.errors import LockctlError

MODES = ("auto", "kitty", "sixel", "halfblock")
QUERY_TIMEOUT_S = 1.0
DEFAULT_CELL = (10, 20)  # VT340 cell, textual-image's own fallback

_TGP_QUERY = "\x1b_Gi=31,s=1,v=1,a=q,t=d,f=24;AAAA\x1b\\"
_CELL_QUERY = "\x1b[16t"
_DA1_QUERY = "\x1b[c"
_TGP_REPLY = re.compile(r"\x1b_G([^\x1b]*)\x1b\\")
_CELL_REPLY = re.compile(r"\x1b\[6;(\d+);(\d+)t")
_DA1_REPLY = re.compile(r"\x1b\[\?([\d;]*)c")
_NO_QUERY_TERMS = ("dumb", "linux")  # the Linux console prints APC strings as text


class Detection(NamedTuple):
    mode: str  # kitty, sixel or halfblock
    cell: tuple[int, int]  # cell width, height in pixels
    reason: str


def parse_replies(data: str) -> tuple[bool, bool, tuple[int, int] | None, bool]:
    """(Kitty graphics OK, Sixel, cell size from CSI 16 t, device attributes seen)."""
    tgp = any(m.group(1).rsplit(";", 1)[-1] == "OK" for m in _TGP_REPLY.finditer(data))
    da1 = _DA1_REPLY.search(data)
    sixel = bool(da1) and "4" in da1.group(1).split(";")  # type: ignore[union-attr]
    cell = None
    m = _CELL_REPLY.search(data)
    if m and int(m.group(1)) > 0 and int(m.group(2)) > 0:
        cell = (int(m.group(2)), int(m.group(1)))
    return tgp, sixel, cell, da1 is not None


def in_multiplexer(env: Mapping[str, str]) -> bool:
    term = env.get("TERM", "")
    return bool(env.get("TMUX")) or term.startswith(("screen", "tmux"))


def _ioctl_cell(fd: int) -> tuple[int, int] | None:
    try:
        import fcntl
        import struct
        import termios

        raw = fcntl.ioctl(fd, termios.TIOCGWINSZ, b"\0" * 8)
        rows, cols, xpix, ypix = struct.unpack("HHHH", raw)
    except (ImportError, OSError):
        return None
    if rows and cols and xpix and ypix:
        return xpix // cols, ypix // rows
    return None


def query_terminal(in_fd: int, out_fd: int, timeout: float = QUERY_TIMEOUT_S) -> str:
    """Send the three queries, read until the device-attributes reply (or timeout)."""
    import select
    import termios
    import tty

    saved = termios.tcgetattr(in_fd)
    data = ""
    try:
        tty.setcbreak(in_fd, termios.TCSANOW)  # no echo: replies are not shown
        os.write(out_fd, (_TGP_QUERY + _CELL_QUERY + _DA1_QUERY).encode())
        deadline = time.monotonic() + timeout
        while not _DA1_REPLY.search(data):
            left = deadline - time.monotonic()
            if left <= 0:
                termios.tcflush(in_fd, termios.TCIFLUSH)  # a partial reply is not keys
                break
            ready, _, _ = select.select([in_fd], [], [], left)
            if ready:
                chunk = os.read(in_fd, 1024)
                if not chunk:
                    break
                data += chunk.decode("latin-1")
    finally:
        termios.tcsetattr(in_fd, termios.TCSANOW, saved)
    return data


def _ttys(in_fd: int | None, out_fd: int | None) -> tuple[int, int] | None:
    try:
        if in_fd is None:
            in_fd = sys.__stdin__.fileno()  # type: ignore[union-attr]
        if out_fd is None:
            out_fd = sys.__stdout__.fileno()  # type: ignore[union-attr]
    except (AttributeError, ValueError, OSError):
        return None
    if sys.platform == "win32" or not (os.isatty(in_fd) and os.isatty(out_fd)):
        return None
    return in_fd, out_fd


def detect(
    requested: str = "auto",
    env: Mapping[str, str] | None = None,
    *,
    in_fd: int | None = None,
    out_fd: int | None = None,
    timeout: float = QUERY_TIMEOUT_S,
) -> Detection:
    """The mode to use for ``requested`` (one of MODES), and the cell size."""
    if requested not in MODES:
        raise LockctlError(f"unknown graphics mode {requested!r}: use one of {', '.join(MODES)}")
    env = os.environ if env is None else env
    if requested == "halfblock":
        return Detection("halfblock", DEFAULT_CELL, "asked for")
    fds = _ttys(in_fd, out_fd)
    if requested == "auto":
        if in_multiplexer(env):
            return Detection("halfblock", DEFAULT_CELL, "inside tmux/screen")
        if env.get("TERM", "") in _NO_QUERY_TERMS:
            return Detection("halfblock", DEFAULT_CELL, f"TERM={env.get('TERM')}")
        if fds is None:
            return Detection("halfblock", DEFAULT_CELL, "not a terminal")
    if fds is None:  # forced, but nobody to ask: textual-image's default cell
        return Detection(requested, DEFAULT_CELL, "asked for")
    cell = _ioctl_cell(fds[1])
    tgp, sixel, cell_reply, answered = parse_replies(query_terminal(*fds, timeout=timeout))
    cell = cell or cell_reply or DEFAULT_CELL
    if requested != "auto":
        return Detection(requested, cell, "asked for")
    if sixel:
        return Detection("sixel", cell, "terminal reports Sixel")
    if tgp:
        return Detection("kitty", cell, "terminal answers the Kitty graphics query")
    why = "no graphics protocol reported" if answered else "terminal did not answer"
    return Detection("halfblock", cell, why)
