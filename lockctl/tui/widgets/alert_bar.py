"""The alert banner: track lost, link lost, video stalled, disk problems, engine failure.

It sits above everything, full width, white on red, three rows tall, and rings the
terminal bell once for each alert that was not showing before: an operator
watching the vehicle rather than the screen still hears it.
"""

from __future__ import annotations

from collections.abc import Iterable

from rich.text import Text
from textual.widgets import Static

#: what to do, per alert prefix, so the banner says more than the fault
HINTS = {
    "TRACK LOST": "thrust neutral - draw a box and press enter to lock again",
    "TRACK COASTING": "thrust neutral - the lock resumes once the tracker holds, else stops in 2 s",
    "LINK LOST": "no vehicle heartbeat - thrust neutral until the link is back",
    "VIDEO STALLED": "no camera frames - check the video link",
    "DISK": "recording in danger - free space or stop the lock",
    "ENGINE": "the engine is not running",
}


def hint_for(alert: str) -> str:
    for prefix, hint in HINTS.items():
        if alert.upper().startswith(prefix):
            return hint
    return ""


class AlertBar(Static):
    """Hidden while there is nothing to say; impossible to miss when there is."""

    DEFAULT_CSS = """
    AlertBar {
        dock: top;
        width: 100%;
        height: auto;
        padding: 1 1;
        background: red;
        color: white;
        text-style: bold;
        display: none;
    }
    AlertBar.-active { display: block; }
    """

    def __init__(self, *, id: str | None = None) -> None:
        super().__init__("", id=id)
        self.alerts: tuple[str, ...] = ()

    def show(self, alerts: Iterable[str]) -> None:
        alerts = tuple(a for a in alerts if a)
        if alerts == self.alerts:
            return
        if any(a not in self.alerts for a in alerts) and self.is_attached:
            self.app.bell()  # heard by an operator who is watching the vehicle
        self.alerts = alerts
        self.set_class(bool(alerts), "-active")
        text = Text(no_wrap=False, overflow="fold")
        for i, alert in enumerate(alerts):
            if i:
                text.append("   ")
            text.append(f"⚠ {alert}", style="bold white on red")
            hint = hint_for(alert)
            if hint and len(alerts) == 1:
                text.append(f"  ({hint})", style="white on red")
        self.update(text)
