"""The preflight checklist in the UI: the vehicle panel's warning line, the list on `p`,
and the items shown in the arming question; against the fake engine and the real one."""

from __future__ import annotations

import html
import re
from pathlib import Path

from lockctl.link.preflight import Measured, evaluate
from lockctl.tui.app import make_app
from lockctl.tui.screens.confirm import ConfirmScreen
from lockctl.tui.screens.preflight import PreflightScreen
from tests.support.fake_engine import FakeEngine
from tests.support.tui_helpers import ready
from tests.support.wait import wait_until_async

PARAMS = {
    "FS_PILOT_INPUT": 0.0,
    "FS_PILOT_TIMEOUT": 3.0,
    "FS_GCS_ENABLE": 0.0,  # with FS_PILOT_INPUT 0: nothing stops a dead topside's thrust
    "FS_GCS_TIMEOUT": 5.0,
    "FS_LEAK_ENABLE": 1.0,
    "SYSID_MYGCS": 255.0,
    "JS_GAIN_DEFAULT": 0.5,
}


class Checks:
    """Like lockctl.link.preflight.Preflight, over fixed parameters."""

    def __init__(self, params: dict[str, float]) -> None:
        self.params = params

    def checks(self):
        m = Measured(
            mode="MANUAL",
            heartbeat_hz=1.0,
            link_ok=True,
            round_trips_s=[0.001],
            sticks=(4, 0, ""),  # the vehicle's RC_CHANNELS followed rovlock's neutral
        )
        return evaluate(self.params, m)


def text_of(app) -> str:
    """The text on the terminal now (from the app's own screenshot)."""
    svg = app.export_screenshot()
    return html.unescape(re.sub(r"<[^>]+>", "", svg)).replace("\xa0", " ")


async def test_panel_line_list_on_p_and_before_arming(engine: FakeEngine) -> None:
    engine.preflight = Checks(PARAMS)
    app = make_app(engine.config, engine=engine, camera_fps=50.0, poll_hz=50.0)
    async with app.run_test(size=(100, 40)) as pilot:
        await ready(pilot, engine)
        panel = app.main.query_one("VehiclePanel")
        line = panel.render_snapshot(app.main.snapshot).plain.splitlines()[-1]
        assert line.startswith("FAIL FS_PILOT_INPUT +") and line.endswith("(p)")
        assert len(line) <= 32  # fits the side column, not wrapped
        await pilot.press("p")
        await wait_until_async(pilot, lambda: isinstance(app.screen, PreflightScreen), what="list")
        await pilot.pause(0.1)
        shown = text_of(app)
        assert "FAIL FS_PILOT_INPUT = 0" in shown and "WARN FS_PILOT_TIMEOUT = 3.0" in shown
        assert "pilot-input failsafe off and no GCS failsafe that disarms" in shown
        assert "OK   mode = MANUAL" in shown and "WARN signing = off" in shown
        await pilot.press("escape")
        await wait_until_async(pilot, lambda: app.screen is app.main, what="back")
        await pilot.press("a")
        await wait_until_async(pilot, lambda: isinstance(app.screen, ConfirmScreen), what="confirm")
        question = app.screen.question
        assert "PREFLIGHT FAIL" in question and "fail FS_PILOT_INPUT" in question
        assert "until someone disarms" in question and "topside_loss" in question
        assert question.splitlines()[-1] == "- warn: FS_GCS_ENABLE, signing"
        await pilot.press("n")
        await wait_until_async(pilot, lambda: app.screen is app.main, what="back")
    assert not engine.called("arm")


async def test_all_ok_shows_no_line(engine: FakeEngine) -> None:
    engine.preflight = Checks(
        {**PARAMS, "FS_PILOT_INPUT": 2.0, "FS_PILOT_TIMEOUT": 1.0, "FS_GCS_ENABLE": 2.0}
    )
    app = make_app(engine.config, engine=engine, camera_fps=50.0, poll_hz=50.0)
    async with app.run_test(size=(80, 24)) as pilot:
        await ready(pilot, engine)
        panel = app.main.query_one("VehiclePanel")
        text = panel.render_snapshot(app.main.snapshot).plain
        # only signing (off in this fixture) is left: a warn line, not a fail
        assert text.splitlines()[-1] == "WARN signing (p)"


async def test_real_engine_checks_the_simulator(tmp_path: Path) -> None:
    from lockctl import engine as engine_mod

    app = make_app(engine_mod.EngineConfig(vehicle="sim", out_dir=tmp_path))
    async with app.run_test(size=(80, 24)) as pilot:
        await wait_until_async(
            pilot,
            lambda: app.main.snapshot is not None and app.main.snapshot.preflight,
            timeout_s=40,
            what="preflight",
        )
        items = dict(app.main.snapshot.preflight)
        assert items["FS_PILOT_TIMEOUT"] == "warn" and items["FS_PILOT_INPUT"] == "ok"
        await pilot.press("p")
        await wait_until_async(pilot, lambda: isinstance(app.screen, PreflightScreen), what="list")
        assert "a dead topside leaves the last thrust on for 3 s" in text_of(app)
        await pilot.press("escape", "q")
        await wait_until_async(pilot, lambda: not app.is_running, timeout_s=20, what="exit")
