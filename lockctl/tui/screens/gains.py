"""Editing the PI gains live: kp and ki per axis, applied through engine.set_gains.

The engine records every change as a gains_changed event, so the form only has to
build a new Gains value.  It does so with the value's own type (``_replace`` on a
NamedTuple, ``dataclasses.replace`` on a dataclass) so it needs nothing from the
control module beyond the field names of ARCHITECTURE.md: Gains(x, y, z, r) of
AxisGains(kp, ki).
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

from textual.app import ComposeResult
from textual.binding import Binding
from textual.containers import Grid, Horizontal, Vertical
from textual.screen import ModalScreen
from textual.widgets import Button, Input, Label, Static

from lockctl.core.control import Gains
from lockctl.tui.safe_input import SafeInput

AXES = (
    ("x", "surge  <- dS"),
    ("y", "sway   <- dX"),
    ("z", "heave  <- dY"),
    ("r", "yaw    <- dYaw"),
)


def _replace(value: Any, **changes: Any) -> Any:
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return dataclasses.replace(value, **changes)
    return value._replace(**changes)


def with_axis(gains: Gains, axis: str, kp: float, ki: float) -> Gains:
    """A copy of ``gains`` with one axis changed."""
    return _replace(gains, **{axis: _replace(getattr(gains, axis), kp=kp, ki=ki)})


class GainsScreen(ModalScreen[Gains | None]):
    """Dismisses with the new Gains, or None when cancelled or unchanged."""

    BINDINGS = [
        Binding("escape", "cancel", "Cancel"),
        Binding("ctrl+s", "apply", "Apply"),
    ]
    DEFAULT_CSS = """
    GainsScreen { align: center middle; }
    GainsScreen > Vertical {
        width: 60; max-width: 100%; height: auto;
        border: thick $accent; background: $surface; padding: 0 1;
    }
    GainsScreen Grid { grid-size: 3; grid-columns: 18 1fr 1fr; height: auto; grid-rows: 3; }
    GainsScreen Label { padding: 1 0 0 0; }
    GainsScreen #buttons { height: auto; align: right middle; }
    GainsScreen Button { margin-left: 2; }
    """

    def __init__(self, gains: Gains) -> None:
        super().__init__()
        self.gains = gains

    def compose(self) -> ComposeResult:
        with Vertical():
            yield Static("[b]PI gains[/b] (per second; enter or ctrl+s applies)")
            with Grid():
                yield Label("axis")
                yield Label("kp")
                yield Label("ki")
                for axis, label in AXES:
                    g = getattr(self.gains, axis)
                    yield Label(f"{axis} {label}")
                    yield SafeInput(f"{g.kp:g}", type="number", id=f"{axis}-kp")
                    yield SafeInput(f"{g.ki:g}", type="number", id=f"{axis}-ki")
            with Horizontal(id="buttons"):
                yield Button("Apply", id="apply", variant="primary")
                yield Button("Cancel", id="cancel")

    def result(self) -> Any:
        gains = self.gains
        for axis, _ in AXES:
            values = []
            for term in ("kp", "ki"):
                text = self.query_one(f"#{axis}-{term}", Input).value.strip()
                try:
                    value = float(text)
                except ValueError:
                    value = math.nan
                if not math.isfinite(value) or value < 0:
                    self.notify(f"{axis} {term}: {text!r} is not a gain >= 0", severity="error")
                    return None
                values.append(value)
            gains = with_axis(gains, axis, values[0], values[1])
        return gains

    def on_input_submitted(self, event: Input.Submitted) -> None:
        self.action_apply()

    def on_button_pressed(self, event: Button.Pressed) -> None:
        if event.button.id == "apply":
            self.action_apply()
        else:
            self.dismiss(None)

    def action_apply(self) -> None:
        gains = self.result()
        if gains is not None:
            self.dismiss(None if gains == self.gains else gains)

    def action_cancel(self) -> None:
        self.dismiss(None)
