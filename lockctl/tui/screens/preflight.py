"""The preflight checklist on ``p`` (and shown before arming): every item, its value, why.

The items come from ``lockctl.link.preflight`` through the engine (``engine.preflight``); this
screen only shows them.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from rich.text import Text
from textual.app import ComposeResult
from textual.binding import Binding
from textual.containers import VerticalScroll
from textual.screen import ModalScreen
from textual.widgets import Static

STYLE = {"ok": "green", "warn": "bold yellow", "fail": "bold white on red"}


def field(check: Any, name: str) -> Any:
    return check.get(name) if isinstance(check, dict) else getattr(check, name, None)


def checklist_text(checks: Sequence[Any], *, only_bad: bool = False) -> Text:
    """Per item a line ``STATUS name = value`` and the why indented below it (fits 80
    columns); ``only_bad`` keeps the warn and fail items."""
    t = Text()
    for c in checks:
        status = str(field(c, "status"))
        if only_bad and status == "ok":
            continue
        value = field(c, "value")
        if t:
            t.append("\n")
        t.append(f"{status.upper():4s}", style=STYLE.get(status, ""))
        t.append(f" {field(c, 'name')}", style="bold")
        t.append(f" = {'-' if value is None else value}\n")
        t.append(f"     {field(c, 'why')}", style="dim" if status == "ok" else "")
    return t


class PreflightScreen(ModalScreen[None]):
    BINDINGS = [Binding("escape,p,q", "close", "Close")]
    DEFAULT_CSS = """
    PreflightScreen { align: center middle; }
    PreflightScreen > VerticalScroll {
        width: 110; max-width: 100%; height: auto; max-height: 100%;
        border: thick $accent; background: $surface; padding: 0 1;
    }
    """

    def __init__(self, checks: Sequence[Any]) -> None:
        super().__init__()
        self.checks = list(checks)

    def compose(self) -> ComposeResult:
        with VerticalScroll():
            if not self.checks:
                yield Static("[b]preflight check[/b]: not run yet (no vehicle link)")
                return
            worst = max(
                (str(field(c, "status")) for c in self.checks), key=("ok", "warn", "fail").index
            )
            head = Text("preflight check: ", style="bold")
            head.append(worst.upper(), style=STYLE.get(worst, ""))
            head.append("  (escape closes; what the vehicle does if the topside dies)")
            yield Static(head)
            yield Static(checklist_text(self.checks))

    def action_close(self) -> None:
        self.dismiss(None)
