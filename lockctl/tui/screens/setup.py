"""Choosing the experiment: tracker, object and disturbance.

The tracker list is the engine's (the seven OpenCV ones, plus ``truth`` with the
simulator only: the oracle exists nowhere else), then the plugin trackers that load.  The
object is ``s`` (the structure), ``l`` (the ladder) or a lowercase alphanumeric code of the
user's own.
"""

from __future__ import annotations

import re
from typing import NamedTuple

from textual.app import ComposeResult
from textual.binding import Binding
from textual.containers import Horizontal, Vertical
from textual.screen import ModalScreen
from textual.widgets import Button, Input, Label, RadioButton, RadioSet, Static

from lockctl.trackers.registry import choices
from lockctl.tui.safe_input import SafeInput

OBJECTS = ("s", "l")
OBJECT_NAMES = {"s": "structure", "l": "ladder"}
DISTURBANCES = ("no", "bubble", "with")
_OWN_CODE = re.compile(r"^[a-z0-9]+$")


def tracker_choices(simulator: bool) -> tuple[str, ...]:
    """The seven, ``truth`` with the simulator, then every plugin tracker that loads (entry
    points of rovlock.trackers, and a module:attribute given to ``live --tracker``)."""
    return choices(simulator)


def _radio(label: str, name: str, on: bool, group: str) -> RadioButton:
    return RadioButton(label, value=on, name=name, id=f"{group}-{name}")


class Experiment(NamedTuple):
    tracker: str
    object: str
    disturbance: str


class SetupScreen(ModalScreen["Experiment | None"]):
    BINDINGS = [
        Binding("escape", "cancel", "Cancel"),
        Binding("ctrl+s", "apply", "Apply"),
    ]
    DEFAULT_CSS = """
    SetupScreen { align: center middle; }
    SetupScreen > Vertical {
        width: 74; max-width: 100%; height: auto; max-height: 100%;
        border: thick $accent; background: $surface; padding: 0 1;
    }
    SetupScreen Horizontal { height: auto; }
    SetupScreen Horizontal > Vertical { height: auto; width: 1fr; }
    SetupScreen RadioSet { width: 1fr; height: auto; }
    SetupScreen #own { width: 1fr; }
    SetupScreen #buttons { align: right middle; }
    SetupScreen Button { margin-left: 2; }
    """

    def __init__(self, current: Experiment, *, simulator: bool) -> None:
        super().__init__()
        self.current = current
        self.simulator = simulator

    def compose(self) -> ComposeResult:
        cur = self.current
        own = "" if cur.object in OBJECTS else cur.object
        with Vertical():
            yield Static("[b]experiment[/b]  (names the recording; not while locked)")
            with Horizontal():
                with RadioSet(id="tracker"):
                    for name in tracker_choices(self.simulator):
                        yield _radio(name, name, name == cur.tracker, "tracker")
                with Vertical():
                    with RadioSet(id="object"):
                        for code in OBJECTS:
                            label = f"{code} {OBJECT_NAMES[code]}"
                            yield _radio(label, code, code == cur.object, "object")
                    yield Label("own object code")
                    yield SafeInput(own, placeholder="e.g. pipe2", id="own")
                with RadioSet(id="disturbance"):
                    for name in DISTURBANCES:
                        yield _radio(name, name, name == cur.disturbance, "dist")
            note = (
                "with the simulator the disturbance also drives it"
                if self.simulator
                else "real vehicle: the disturbance names the file; mark events with m"
            )
            yield Static(note, classes="note")
            with Horizontal(id="buttons"):
                yield Button("Apply (ctrl+s)", id="apply", variant="primary")
                yield Button("Cancel", id="cancel")

    def _chosen(self, set_id: str, fallback: str) -> str:
        pressed = self.query_one(f"#{set_id}", RadioSet).pressed_button
        return pressed.name if pressed is not None and pressed.name else fallback

    def result(self) -> Experiment | None:
        """What the form says, or None (with a notification) when it is not valid."""
        own = self.query_one("#own", Input).value.strip()
        if own and not _OWN_CODE.match(own):
            self.notify(f"object code {own!r}: lowercase letters and digits only", severity="error")
            return None
        obj = own or self._chosen("object", self.current.object)
        return Experiment(
            self._chosen("tracker", self.current.tracker),
            obj,
            self._chosen("disturbance", self.current.disturbance),
        )

    def on_button_pressed(self, event: Button.Pressed) -> None:
        if event.button.id == "apply":
            self.action_apply()
        else:
            self.dismiss(None)

    def action_apply(self) -> None:
        result = self.result()
        if result is not None:
            self.dismiss(result)

    def action_cancel(self) -> None:
        self.dismiss(None)
