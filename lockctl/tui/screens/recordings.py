"""The recordings in the output folder, with their summaries.

Listing is instant (names, sizes, times); the summaries (duration, frames,
tracker) need the file opened, so a thread worker reads them one by one and
fills the table as it goes.  ``.mcap.part`` files are listed but not opened: one
may be the recording being written right now (and a crashed one is for
``rovlock recover``).
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import NamedTuple

from textual import work
from textual.app import ComposeResult
from textual.binding import Binding
from textual.screen import Screen
from textual.widgets import DataTable, Footer, Static

from lockctl.tui.fmt import DASH, duration, size_bytes
from recorder.formats import CAMERA_TOPICS
from recorder.naming import PART_SUFFIX, RECORDING_SUFFIXES, parse_name


class Summary(NamedTuple):
    duration: str
    frames: str
    note: str


def list_recordings(folder: Path) -> list[Path]:
    """Finished and unfinished recordings, newest first."""
    if not folder.is_dir():
        return []
    files = [p for p in folder.iterdir() if p.name.endswith(RECORDING_SUFFIXES)]
    return sorted(files, key=lambda p: (p.stat().st_mtime, p.name), reverse=True)


def experiment_of(path: Path) -> str:
    try:
        acq = parse_name(path.name)  # NAME.mcap.part too
    except Exception as exc:  # noqa: BLE001 - a stray name is shown, not fatal
        return f"(name: {exc})"[:40]
    return f"{acq.disturbance} {acq.object} {acq.tracker} r{acq.repeat}"


def summarise(path: Path) -> Summary:
    """What the file holds; never raises (the reason goes in the note)."""
    if path.name.endswith(PART_SUFFIX):
        return Summary(DASH, DASH, "unfinished: in progress, or rovlock recover")
    try:
        from recorder.read.reader import open_recording

        with open_recording(path) as rec:
            frames = sum(rec.topics.get(t, ("", 0))[1] for t in CAMERA_TOPICS)
            span = (rec.end_ns - rec.start_ns) / 1e9 if rec.end_ns > rec.start_ns else 0.0
            note = "truncated" if rec.truncated else "complete"
            damage = rec.verify()  # every chunk's CRC: a damaged file must not look good
            if damage:
                more = f" (+{len(damage) - 1})" if len(damage) > 1 else ""
                note = f"DAMAGED {damage[0].describe(rec.start_ns)}{more}"
            return Summary(duration(span), str(frames), note[:80])
    except Exception as exc:  # noqa: BLE001 - one bad file must not hide the others
        return Summary(DASH, DASH, f"unreadable: {exc}"[:60])


class RecordingsScreen(Screen[None]):
    BINDINGS = [
        Binding("escape,r", "close", "Back"),
        Binding("f5", "reload", "Reload"),
    ]
    DEFAULT_CSS = """
    RecordingsScreen DataTable { height: 1fr; }
    RecordingsScreen #where { height: 1; padding: 0 1; background: $boost; }
    """

    def __init__(self, folder: Path) -> None:
        super().__init__()
        self.folder = Path(folder)
        self.summarised = 0  # rows whose summary has been filled in (tests wait on it)

    def compose(self) -> ComposeResult:
        yield Static(f"recordings in {self.folder}", id="where")
        yield DataTable(cursor_type="row", zebra_stripes=True)
        yield Footer()

    def on_mount(self) -> None:
        table = self.query_one(DataTable)
        for name in ("file", "experiment", "size", "modified", "duration", "frames", "note"):
            table.add_column(name, key=name)
        self.action_reload()

    def action_reload(self) -> None:
        table = self.query_one(DataTable)
        table.clear()
        self.summarised = 0
        paths = list_recordings(self.folder)
        for p in paths:
            st = p.stat()
            modified = time.strftime("%Y-%m-%d %H:%M", time.localtime(st.st_mtime))
            table.add_row(
                p.name, experiment_of(p), size_bytes(st.st_size), modified, "…", "…", "", key=p.name
            )
        if not paths:
            self.query_one("#where", Static).update(
                f"no recordings in {self.folder} yet: lock on a box to make one"
            )
        self._summaries(paths)

    @work(thread=True, exclusive=True, group="summaries")
    def _summaries(self, paths: list[Path]) -> None:
        for p in paths:
            summary = summarise(p)
            self.app.call_from_thread(self._fill, p.name, summary)

    def _fill(self, key: str, summary: Summary) -> None:
        table = self.query_one(DataTable)
        try:
            table.update_cell(key, "duration", summary.duration)
            table.update_cell(key, "frames", summary.frames)
            table.update_cell(key, "note", summary.note, update_width=True)
        except Exception:  # noqa: BLE001 - the table was reloaded meanwhile
            return
        self.summarised += 1

    def action_close(self) -> None:
        self.dismiss(None)
