"""The verdict card after each run of a campaign: the run's figures, keep or discard.

The figures are recorder/run_card.py's, read back from the finished recording.  ``k``
keeps the run, ``d`` discards it (the file stays on disk; the plan file flags it, the
manifest says so and reports leave it out unless asked), ``escape`` decides later (the
run counts as it ended, like a bench run).
"""

from __future__ import annotations

from textual.app import ComposeResult
from textual.binding import Binding
from textual.containers import Horizontal, Vertical
from textual.screen import ModalScreen
from textual.widgets import Button, Static

from recorder.campaign import counts
from recorder.run_card import RunCard


class VerdictScreen(ModalScreen["str | None"]):
    BINDINGS = [
        Binding("k", "keep", "Keep"),
        Binding("d", "discard", "Discard"),
        Binding("escape", "later", "Later"),
    ]
    DEFAULT_CSS = """
    VerdictScreen { align: center middle; }
    VerdictScreen > Vertical {
        width: 78; max-width: 100%; height: auto; max-height: 100%;
        border: thick $accent; background: $surface; padding: 0 1;
    }
    VerdictScreen #buttons { height: auto; align: right middle; }
    VerdictScreen Button { margin-left: 2; }
    """

    def __init__(self, card: RunCard) -> None:
        super().__init__()
        self.card = card

    def compose(self) -> ComposeResult:
        card = self.card
        held = counts(card.ended)
        verdict = (
            "[green]counts for its cell[/green]"
            if held
            else "[red]does not count: the cell needs another run[/red]"
        )
        with Vertical():
            yield Static(f"[b]run finished[/b]  {verdict}")
            yield Static("\n".join(card.lines()), id="card")
            with Horizontal(id="buttons"):
                yield Button("Keep (k)", id="keep", variant="success")
                yield Button("Discard (d)", id="discard", variant="error")
                yield Button("Later (esc)", id="later")

    def on_button_pressed(self, event: Button.Pressed) -> None:
        self.dismiss({"keep": "keep", "discard": "discard"}.get(event.button.id or ""))

    def action_keep(self) -> None:
        self.dismiss("keep")

    def action_discard(self) -> None:
        self.dismiss("discard")

    def action_later(self) -> None:
        self.dismiss(None)
