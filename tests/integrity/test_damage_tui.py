"""The TUI's recordings screen (the real Textual app, via Pilot) marks a damaged file."""

from __future__ import annotations

import asyncio
import shutil
from collections.abc import Callable
from pathlib import Path

from textual.app import App

from lockctl.tui.screens.recordings import RecordingsScreen
from tests.support.damage import flipped, mid_chunk, spots


def test_recordings_screen_marks_a_damaged_recording(
    clean: Callable[[str], Path], tmp_path: Path
) -> None:
    asyncio.run(asyncio.wait_for(_check(clean, tmp_path), timeout=60))


async def _check(clean: Callable[[str], Path], tmp_path: Path) -> None:
    src = clean("no-disturb-s-kcf.mcap")
    shutil.copy(src, tmp_path / src.name)
    bad = flipped(src, tmp_path / "bubble-disturb-s-kcf.mcap", spots(src)["records"])
    screen = RecordingsScreen(tmp_path)

    class _App(App[None]):
        def on_mount(self) -> None:
            self.push_screen(screen)

    async with _App().run_test(size=(160, 30)) as pilot:
        for _ in range(200):  # bounded: the summaries are filled in by a worker thread
            if screen.summarised == 2:
                break
            await asyncio.sleep(0.05)
            await pilot.pause()
        table = screen.query_one("DataTable")
        rows = {table.get_row_at(i)[0]: table.get_row_at(i) for i in range(table.row_count)}
    assert rows[src.name][6] == "complete"
    assert str(rows[bad.name][6]).startswith(f"DAMAGED chunk {mid_chunk(src)} at byte")
