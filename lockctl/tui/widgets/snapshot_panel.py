"""The base of the panels that each show one part of an engine snapshot."""

from __future__ import annotations

from typing import ClassVar

from rich.text import Text
from textual.widgets import Static

from lockctl.engine.config import EngineSnapshot


class SnapshotPanel(Static):
    """A titled panel redrawn from a snapshot, only when its text changes (the UI polls
    snapshots at 10 Hz; an unchanged panel costs no layout or repaint)."""

    TITLE: ClassVar[str] = ""

    def __init__(self, *, id: str | None = None, classes: str | None = None) -> None:
        super().__init__("", id=id, classes=classes)
        self.border_title = self.TITLE
        self._last: str = ""

    def show(self, snap: EngineSnapshot) -> None:
        text = self.render_snapshot(snap)
        if text.plain != self._last:
            self._last = text.plain
            self.update(text)

    @staticmethod
    def render_snapshot(snap: EngineSnapshot) -> Text:
        raise NotImplementedError
