"""SVG snapshots of the main screen (pytest-textual-snapshot): 80x24, 160x48, and an alert.

The content is deterministic: the fake engine's generated frames, a box drawn by
keys, and 30 frames each waited for, so the sparklines hold exactly 30 samples.
Update after an intended change with: pytest tests/tui --snapshot-update
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from lockctl.tui.app import make_app
from tests.support.fake_engine import FakeConfig, FakeEngine
from tests.support.tui_helpers import advance, ready
from tests.support.wait import wait_until_async

FIXED_DIR = Path("/nonexistent/rovlock-snapshots")  # the name shown must not depend on tmp


def locked_app(alerts: tuple[str, ...] = ()) -> tuple[Any, Any]:
    engine = FakeEngine(FakeConfig(out_dir=FIXED_DIR))
    engine._next_name = lambda: "no-disturb-s-csrt.mcap"  # type: ignore[method-assign]
    app = make_app(engine.config, engine=engine, camera_fps=50.0, poll_hz=50.0)

    async def run_before(pilot: Any) -> None:
        await ready(pilot, engine)
        await pilot.press("c", "right", "right", "shift+down", "enter")
        await wait_until_async(pilot, lambda: engine.state == "locked", what="locked")
        await advance(pilot, engine, 30)
        if alerts:
            engine.state = "lost"
            engine.alerts = alerts
            await wait_until_async(pilot, lambda: app.main.alert_bar.alerts == alerts, what="alert")
        await pilot.pause()

    return app, run_before


def test_main_screen_80x24(snap_compare: Any) -> None:
    app, run_before = locked_app()
    assert snap_compare(app, terminal_size=(80, 24), run_before=run_before)


def test_main_screen_160x48(snap_compare: Any) -> None:
    app, run_before = locked_app()
    assert snap_compare(app, terminal_size=(160, 48), run_before=run_before)


def test_main_screen_track_lost_80x24(snap_compare: Any) -> None:
    app, run_before = locked_app(alerts=("TRACK LOST",))
    assert snap_compare(app, terminal_size=(80, 24), run_before=run_before)
