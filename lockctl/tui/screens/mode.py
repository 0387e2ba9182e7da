"""Choosing the flight mode: the four a locking session uses, by ArduSub name.

MANUAL passes the lock's commands straight to the thrusters; STABILIZE, ALT_HOLD
and POSHOLD let the autopilot hold attitude, depth, or position on top of them.
"""

from __future__ import annotations

from textual.app import ComposeResult
from textual.binding import Binding
from textual.containers import Vertical
from textual.screen import ModalScreen
from textual.widgets import OptionList, Static
from textual.widgets.option_list import Option

MODES = (
    ("MANUAL", "no stabilisation: the lock's commands as they are"),
    ("STABILIZE", "attitude held by the autopilot"),
    ("ALT_HOLD", "attitude and depth held"),
    ("POSHOLD", "attitude, depth and position held"),
)


class ModeScreen(ModalScreen["str | None"]):
    BINDINGS = [Binding("escape", "cancel", "Cancel")]
    DEFAULT_CSS = """
    ModeScreen { align: center middle; }
    ModeScreen > Vertical {
        width: 70; max-width: 100%; height: auto;
        border: thick $accent; background: $surface; padding: 0 1;
    }
    ModeScreen OptionList { height: auto; }
    """

    def __init__(self, current: str) -> None:
        super().__init__()
        self.current = current

    def compose(self) -> ComposeResult:
        with Vertical():
            yield Static(f"[b]flight mode[/b] (now {self.current or '?'}; enter sets it)")
            yield OptionList(*(Option(f"{name:<10} {what}", id=name) for name, what in MODES))

    def on_mount(self) -> None:
        options = self.query_one(OptionList)
        names = [name for name, _ in MODES]
        options.highlighted = names.index(self.current) if self.current in names else 0
        options.focus()

    def on_option_list_option_selected(self, event: OptionList.OptionSelected) -> None:
        self.dismiss(event.option.id)

    def action_cancel(self) -> None:
        self.dismiss(None)
