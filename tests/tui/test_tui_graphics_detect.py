"""``--graphics auto`` against a real pseudo-terminal and a scripted terminal at its other end.

The terminal side reads what detect() writes and answers as a given terminal
would (Kitty, a Sixel terminal, a plain one, one that never answers, one behind a
slow SSH link).  Checked: the mode chosen, that detect() returns within its
deadline, that no reply is left in the input for Textual to read as keys, and
that inside tmux nothing is sent at all.
"""

from __future__ import annotations

import fcntl
import os
import select
import struct
import termios
import threading
import time
from collections.abc import Iterator

import pytest

from lockctl.tui.graphics import DEFAULT_CELL, detect, parse_replies

KITTY = "\x1b_Gi=31;OK\x1b\\\x1b[6;20;10t\x1b[?62;52c"
SIXEL = "\x1b[6;16;8t\x1b[?62;4;9;22c"  # e.g. foot, xterm -ti vt340 (no Kitty reply)
PLAIN = "\x1b[?62;22c"  # VTE / GNOME Terminal: device attributes only


class Terminal:
    """The far end of a pty: answers the device-attributes query with ``reply``."""

    def __init__(self, master: int, reply: str | None, delay_s: float = 0.0) -> None:
        self.master, self.reply, self.delay_s = master, reply, delay_s
        self.received = b""
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _run(self) -> None:
        answered = False
        while not self._stop.is_set():
            ready, _, _ = select.select([self.master], [], [], 0.02)
            if ready:
                try:
                    self.received += os.read(self.master, 4096)
                except OSError:
                    return
            if not answered and self.reply is not None and b"\x1b[c" in self.received:
                answered = True
                self._stop.wait(self.delay_s)  # the link's round trip
                os.write(self.master, self.reply.encode())

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=5)


@pytest.fixture
def pty_pair() -> Iterator[tuple[int, int]]:
    master, slave = os.openpty()
    yield master, slave
    os.close(slave)
    os.close(master)


def run_detect(
    pty_pair: tuple[int, int],
    reply: str | None,
    *,
    requested: str = "auto",
    env: dict[str, str] | None = None,
    delay_s: float = 0.0,
    timeout: float = 1.0,
) -> tuple[object, float, Terminal]:
    master, slave = pty_pair
    terminal = Terminal(master, reply, delay_s)
    t0 = time.monotonic()
    try:
        got = detect(
            requested, env or {"TERM": "xterm-256color"}, in_fd=slave, out_fd=slave, timeout=timeout
        )
    finally:
        elapsed = time.monotonic() - t0
        terminal.close()
    return got, elapsed, terminal


def leftover_input(slave: int) -> bytes:
    """What Textual would read as keystrokes after detection."""
    ready, _, _ = select.select([slave], [], [], 0.1)
    return os.read(slave, 4096) if ready else b""


def test_kitty_is_detected(pty_pair: tuple[int, int]) -> None:
    got, _, terminal = run_detect(pty_pair, KITTY)
    assert got.mode == "kitty" and got.cell == (10, 20)  # type: ignore[attr-defined]
    assert b"\x1b_G" in terminal.received and b"a=q" in terminal.received
    assert leftover_input(pty_pair[1]) == b""


def test_sixel_is_detected_and_the_window_size_ioctl_wins(pty_pair: tuple[int, int]) -> None:
    # rows, cols, x pixels, y pixels: 9x18 px cells, as the window-size ioctl tells them
    fcntl.ioctl(pty_pair[1], termios.TIOCSWINSZ, struct.pack("HHHH", 24, 80, 720, 432))
    got, _, _ = run_detect(pty_pair, SIXEL)
    assert got.mode == "sixel" and got.cell == (9, 18)  # type: ignore[attr-defined]


def test_cell_size_from_the_reply_when_the_ioctl_has_no_pixels(pty_pair: tuple[int, int]) -> None:
    got, _, _ = run_detect(pty_pair, SIXEL)
    assert got.cell == (8, 16)  # type: ignore[attr-defined]


def test_a_plain_terminal_gets_half_blocks_at_once(pty_pair: tuple[int, int]) -> None:
    got, elapsed, _ = run_detect(pty_pair, PLAIN)
    assert got.mode == "halfblock" and "no graphics" in got.reason  # type: ignore[attr-defined]
    assert elapsed < 0.5  # answered: no waiting out the timeout
    assert leftover_input(pty_pair[1]) == b""


def test_a_slow_link_is_waited_for_and_leaves_no_keys(pty_pair: tuple[int, int]) -> None:
    # textual-image waits 0.1 s per query; over this link its reply would come as keys
    got, elapsed, _ = run_detect(pty_pair, KITTY, delay_s=0.3)
    assert got.mode == "kitty" and elapsed >= 0.3  # type: ignore[attr-defined]
    assert leftover_input(pty_pair[1]) == b""


def test_a_silent_terminal_does_not_hang(pty_pair: tuple[int, int]) -> None:
    got, elapsed, _ = run_detect(pty_pair, None, timeout=0.3)
    assert got.mode == "halfblock" and "did not answer" in got.reason  # type: ignore[attr-defined]
    assert 0.3 <= elapsed < 1.5


def test_inside_tmux_nothing_is_asked(pty_pair: tuple[int, int]) -> None:
    env = {"TMUX": "/tmp/tmux-1000/default,4242,0", "TERM": "screen-256color"}
    got, elapsed, terminal = run_detect(pty_pair, KITTY, env=env)
    assert got.mode == "halfblock" and "tmux" in got.reason  # type: ignore[attr-defined]
    assert terminal.received == b"" and elapsed < 0.2


def test_forced_mode_is_kept_even_if_the_terminal_says_otherwise(
    pty_pair: tuple[int, int],
) -> None:
    got, _, _ = run_detect(pty_pair, PLAIN, requested="sixel")
    assert got.mode == "sixel" and got.cell == DEFAULT_CELL  # type: ignore[attr-defined]


def test_not_a_terminal_is_half_blocks(tmp_path: object) -> None:
    r, w = os.pipe()
    try:
        got = detect("auto", {"TERM": "xterm-kitty"}, in_fd=r, out_fd=w)
    finally:
        os.close(r)
        os.close(w)
    assert got.mode == "halfblock" and got.reason == "not a terminal"


def test_replies_are_parsed_whatever_their_order() -> None:
    assert parse_replies(KITTY) == (True, False, (10, 20), True)
    assert parse_replies(SIXEL) == (False, True, (8, 16), True)
    assert parse_replies("\x1b_Gi=31;ENOTSUPPORTED:x\x1b\\" + PLAIN) == (False, False, None, True)
    assert parse_replies("") == (False, False, None, False)
