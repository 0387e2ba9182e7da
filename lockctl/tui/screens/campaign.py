"""The campaign screen (key ``n``): the plan's grid and the next cell.

One row per cell (series, object, tracker): runs done of wanted, failed, discarded,
``.part`` files left by a crash, missing, and the last runs with how they ended and
their verdicts.  ``enter`` on a row chooses that cell for the next lock (tracker, object
and series go to the engine); ``x`` chooses the next cell the plan wants.  Made for
80x24: the table scrolls, the summary line and the footer stay.
"""

from __future__ import annotations

from textual.app import ComposeResult
from textual.binding import Binding
from textual.containers import Vertical
from textual.screen import ModalScreen
from textual.widgets import DataTable, Footer, Static

from recorder.campaign import Campaign, Cell

Key = tuple[str, str, str]


def _runs(cell: Cell) -> str:
    marks = {"done": "", "failed": "!", "discarded": "x"}
    out = []
    for r in cell.runs[-3:]:
        verdict = {"keep": "k", "discard": "d"}.get(r.verdict, "?")
        ended = r.ended.replace("track lost: ", "LOST ").replace("failsafe: ", "")
        out.append(f"{marks[r.state]}r{r.repeat} {ended[:12]} {verdict}")
    return ", ".join(out)


class CampaignScreen(ModalScreen["Key | None"]):
    BINDINGS = [
        Binding("escape,n", "close", "Close"),
        Binding("x", "choose_next", "Next cell"),
        Binding("enter", "choose", "Choose", priority=True),
    ]
    DEFAULT_CSS = """
    CampaignScreen { align: center middle; }
    CampaignScreen > Vertical {
        width: 100%; height: 100%; border: thick $accent; background: $surface;
    }
    CampaignScreen #summary { height: auto; padding: 0 1; }
    CampaignScreen DataTable { height: 1fr; }
    """

    def __init__(self, state: Campaign, current: Key | None = None) -> None:
        super().__init__()
        self.state = state
        self.current = current

    def compose(self) -> ComposeResult:
        with Vertical():
            yield Static(self._summary(), id="summary")
            yield DataTable(id="grid", cursor_type="row", zebra_stripes=True)
        yield Footer()

    def _summary(self) -> str:
        doc = self.state.to_json()
        plan = self.state.plan
        nxt = self.state.next
        cur = "-".join(self.current) if self.current else "?"
        head = (
            f"[b]campaign[/b] {doc['runs_done']}/{doc['runs_wanted']} runs, "
            f"{plan.duration_s:g} s each"
        )
        tail = f"next [b]{nxt.name}[/b]" if nxt is not None else "[b]complete[/b]"
        outside = (
            f"; {len(self.state.outside)} file(s) outside the plan" if self.state.outside else ""
        )
        return f"{head}; {tail}; set: {cur}{outside}"

    def on_mount(self) -> None:
        table = self.query_one(DataTable)
        for label, key in (
            ("cell", "cell"),
            ("done", "done"),
            ("fail", "fail"),
            ("disc", "disc"),
            ("part", "part"),
            ("miss", "miss"),
            ("runs", "runs"),
        ):
            table.add_column(label, key=key)
        nxt = self.state.next
        row = 0
        for i, cell in enumerate(self.state.cells):
            name = " ".join(cell.key)
            if nxt is not None and cell.key == nxt.key:
                name, row = f"> {name}", i
            table.add_row(
                name,
                f"{len(cell.of('done'))}/{cell.wanted}",
                str(len(cell.of("failed"))),
                str(len(cell.of("discarded"))),
                str(len(cell.parts)),
                str(cell.missing),
                _runs(cell),
                key="|".join(cell.key),
            )
        table.move_cursor(row=row)
        table.focus()

    def selected(self) -> Key | None:
        table = self.query_one(DataTable)
        if not self.state.cells:
            return None
        return self.state.cells[table.cursor_row].key

    def on_data_table_row_selected(self, event: DataTable.RowSelected) -> None:
        event.stop()
        self.action_choose()

    def action_choose(self) -> None:
        self.dismiss(self.selected())

    def action_choose_next(self) -> None:
        nxt = self.state.next
        if nxt is None:
            self.notify("The campaign is complete", severity="information")
            return
        self.dismiss(nxt.key)

    def action_close(self) -> None:
        self.dismiss(None)
