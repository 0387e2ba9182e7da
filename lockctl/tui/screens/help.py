"""The help screen on ``?``: every key, what it does, and the safety notes."""

from __future__ import annotations

from rich.table import Table
from textual.app import ComposeResult
from textual.binding import Binding
from textual.containers import VerticalScroll
from textual.screen import ModalScreen
from textual.widgets import Static

#: (key, what it does) - the one list the help screen and docs/tui.md describe
KEYS = (
    ("space", "E-STOP: neutral thrust and disarm (works on every screen)"),
    ("q", "quit safely: neutral, recording finished, then exit"),
    ("c", "new reference box in the centre of the camera view"),
    ("mouse drag", "draw the reference box on the camera view"),
    ("arrows", "move the box (1/80 of the frame width per press)"),
    ("shift+arrows", "resize the box (keeps its centre)"),
    ("+ / -", "grow / shrink the box by 10%"),
    ("enter", "lock on the box: starts the recording"),
    ("escape", "drop the box being drawn"),
    ("s", "stop the lock: neutral, recording finished"),
    ("a", "arm or disarm (asks first)"),
    ("o", "flight mode: MANUAL, STABILIZE, ALT_HOLD, POSHOLD"),
    ("t", "tracker, object and disturbance (not while locked)"),
    ("g", "edit the PI gains live (each change is recorded)"),
    ("m", "mark an event in the recording; in a campaign run: the cued push is done"),
    ("n", "the campaign (with a plan in --out): the grid, choose a cell, next cell"),
    ("r", "recordings in the output folder"),
    ("p", "the preflight checklist: failsafes, gain, mode, signing, link"),
    ("?", "this help"),
)


class HelpScreen(ModalScreen[None]):
    BINDINGS = [
        Binding("escape,question_mark,q", "close", "Close"),
    ]
    DEFAULT_CSS = """
    HelpScreen { align: center middle; }
    HelpScreen > VerticalScroll {
        width: 76; max-width: 100%; height: auto; max-height: 100%;
        border: thick $accent; background: $surface; padding: 0 1;
    }
    """

    def compose(self) -> ComposeResult:
        table = Table(box=None, show_header=False, padding=(0, 1), expand=True)
        table.add_column(style="bold cyan", no_wrap=True)
        table.add_column()
        for key, what in KEYS:
            table.add_row(key, what)
        with VerticalScroll():
            yield Static("[b]rovlock live - keys[/b]  (escape closes)")
            yield Static(table)
            yield Static(
                "In the forms: tab moves between fields, enter picks an option, ctrl+s "
                "applies, escape cancels. The engine runs the control loop, not this "
                "screen: its failsafes (track lost, link lost, video stalled) act without it.",
                classes="note",
            )

    def action_close(self) -> None:
        self.dismiss(None)
