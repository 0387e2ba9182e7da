"""The app against the fake engine: lock, stop, e-stop everywhere, quit, alerts, settings."""

from __future__ import annotations

import math
import threading
from pathlib import Path

import pytest

from lockctl.core.control import AxisGains
from lockctl.tui.app import make_app
from lockctl.tui.screens.confirm import ConfirmScreen
from lockctl.tui.screens.gains import GainsScreen
from lockctl.tui.screens.help import HelpScreen
from lockctl.tui.screens.mode import ModeScreen
from lockctl.tui.screens.recordings import RecordingsScreen
from lockctl.tui.screens.setup import SetupScreen
from tests.support.fake_engine import FakeConfig, FakeEngine
from tests.support.tui_helpers import advance, ready, settle
from tests.support.wait import wait_until_async


def app_for(engine: FakeEngine):
    return make_app(engine.config, engine=engine, camera_fps=50.0, poll_hz=50.0)


async def test_lock_shows_deviations_and_commands_then_stop(engine: FakeEngine) -> None:
    app = app_for(engine)
    async with app.run_test(size=(80, 24)) as pilot:
        await ready(pilot, engine)
        await pilot.press("c", "enter")
        await wait_until_async(pilot, lambda: engine.state == "locked", what="locked")
        await advance(pilot, engine, 12)
        main = app.main
        assert main.lock_panel.render_snapshot(main.snapshot).plain.startswith(" LOCKED ")
        history = main.telemetry.history("dx")
        finite = [v for v in history if math.isfinite(v)]
        assert len(finite) == 12 and len(set(finite)) > 1  # the deviation moved, frame by frame
        assert "● REC" in main.recording.render_snapshot(main.snapshot).plain
        assert main.camera.ref_box == engine.ref_box and main.camera.track_box == engine.box
        name = engine.recording
        await pilot.press("s")
        await wait_until_async(pilot, lambda: engine.called("stop_lock"), what="stop_lock")
        await wait_until_async(pilot, lambda: main.state == "idle", what="idle shown")
    assert engine.finished == [name] == ["no-disturb-s-csrt.mcap"]


async def test_a_refused_lock_is_reported_and_sends_nothing_else(engine: FakeEngine) -> None:
    engine.fail["start_lock"] = "MOSSE failed on its first update for this box size"
    app = app_for(engine)
    async with app.run_test(size=(80, 24)) as pilot:
        await ready(pilot, engine)
        await pilot.press("c", "enter")
        await wait_until_async(pilot, lambda: app._notifications, what="notification")
        texts = [n.message for n in app._notifications]
        assert any("MOSSE failed" in t for t in texts)
        assert app.main.camera.draft is not None  # kept, so the operator can adjust it
        assert engine.state == "idle" and len(engine.called("start_lock")) == 1


SCREENS = ["main", "help", "setup", "gains", "arm", "recordings", "mode"]


@pytest.mark.parametrize("where", SCREENS)
async def test_estop_works_from_every_screen(engine: FakeEngine, where: str) -> None:
    app = app_for(engine)
    async with app.run_test(size=(80, 24)) as pilot:
        await ready(pilot, engine)
        await pilot.press("c", "enter")
        await wait_until_async(pilot, lambda: engine.state == "locked", what="locked")
        engine.armed = True
        keys = {
            "main": "",
            "help": "question_mark",
            "setup": "",
            "gains": "g",
            "arm": "a",
            "recordings": "r",
            "mode": "o",
        }
        kinds = {
            "help": HelpScreen,
            "gains": GainsScreen,
            "arm": ConfirmScreen,
            "recordings": RecordingsScreen,
            "setup": SetupScreen,
            "mode": ModeScreen,
        }
        if where == "setup":
            app.open_setup()  # 't' is refused while locked; the screen itself must not block
        elif keys[where]:
            await pilot.press(keys[where])
        if where != "main":
            await wait_until_async(pilot, lambda: isinstance(app.screen, kinds[where]), what=where)
            if where in ("gains", "setup"):
                await wait_until_async(pilot, lambda: app.screen.query("Input"), what="text fields")
                app.screen.query("Input").first().focus()
                await pilot.pause()
                assert app.focused is not None and app.focused.id in ("x-kp", "own")
        await pilot.press("space")
        await wait_until_async(pilot, lambda: engine.called("estop"), what="estop")
        assert engine.armed is False and engine.state == "idle"
        assert engine.command == (0, 0, 500, 0)
        assert not engine.called("close")  # stopped, not quit


async def test_estop_jumps_the_queue_and_drops_pending_requests(engine: FakeEngine) -> None:
    engine.gate = threading.Event()
    app = app_for(engine)
    async with app.run_test(size=(80, 24)) as pilot:
        await ready(pilot, engine)
        await pilot.press("m")  # a slow call now holds the command thread
        await wait_until_async(pilot, lambda: engine.called("mark"), what="slow call running")
        await pilot.press("c", "enter")  # queued behind it
        await pilot.press("space")
        await wait_until_async(pilot, lambda: engine.called("estop"), what="estop while busy")
        assert not engine.called("start_lock")
        engine.gate.set()
        await pilot.press("m")  # the queue still works afterwards
        await wait_until_async(pilot, lambda: len(engine.called("mark")) == 2, what="next request")
    assert not engine.called("start_lock") and engine.state != "locked"


async def test_q_closes_the_engine_then_exits(engine: FakeEngine) -> None:
    app = app_for(engine)
    async with app.run_test(size=(80, 24)) as pilot:
        await ready(pilot, engine)
        await pilot.press("c", "enter")
        await wait_until_async(pilot, lambda: engine.state == "locked", what="locked")
        await pilot.press("q")
        await wait_until_async(pilot, lambda: not app.is_running, what="exit")
    assert engine.called("close")[0] == ()
    assert [c for c, _ in engine.calls].index("close") < len(engine.calls)
    assert engine.closed and engine.finished == ["no-disturb-s-csrt.mcap"]
    assert app.return_code == 0


async def test_unmount_closes_the_engine_whatever_ends_the_app(engine: FakeEngine) -> None:
    app = app_for(engine)
    async with app.run_test(size=(80, 24)) as pilot:
        await ready(pilot, engine)
        app.exit(5)  # not via q: the safety net must close the engine anyway
    assert engine.closed


@pytest.mark.parametrize(
    "alert", ["TRACK LOST", "LINK LOST", "DISK ERROR: No space left on device"]
)
async def test_alerts_appear_at_once_and_clear(engine: FakeEngine, alert: str) -> None:
    app = app_for(engine)
    async with app.run_test(size=(80, 24)) as pilot:
        await ready(pilot, engine)
        bar = app.main.alert_bar
        assert not bar.display or not bar.has_class("-active")
        engine.alerts = (alert,)
        await wait_until_async(pilot, lambda: bar.region.height > 0, what="alert laid out")
        assert bar.has_class("-active") and alert in str(bar.render())
        assert bar.region.height >= 3 and bar.region.width == 80  # a banner, not a line
        engine.alerts = ()
        await wait_until_async(pilot, lambda: not bar.has_class("-active"), what="alert cleared")


async def test_a_coasting_lock_is_shown_as_coasting_not_locked(engine: FakeEngine) -> None:
    """Under ``--policy coast`` a paused lock is still LOCKED in the core but sends neutral:
    the panel says COASTING and the banner says what happens next (lockctl.core.lost_policy)."""
    app = app_for(engine)
    async with app.run_test(size=(80, 24)) as pilot:
        await ready(pilot, engine)
        await pilot.press("c", "enter")
        await wait_until_async(pilot, lambda: engine.state == "locked", what="locked")
        main, bar = app.main, app.main.alert_bar
        engine.coasting, engine.alerts = True, ("TRACK COASTING",)
        await wait_until_async(pilot, lambda: bar.has_class("-active"), what="coast shown")
        assert main.lock_panel.render_snapshot(main.snapshot).plain.startswith(" COASTING ")
        assert "TRACK COASTING" in str(bar.render()) and "resumes" in str(bar.render())
        engine.coasting, engine.alerts = False, ()
        await wait_until_async(pilot, lambda: not bar.has_class("-active"), what="resumed")
        assert main.lock_panel.render_snapshot(main.snapshot).plain.startswith(" LOCKED ")


async def test_engine_that_cannot_start_is_shown_not_a_crash(tmp_path: Path) -> None:
    engine = FakeEngine(FakeConfig(out_dir=tmp_path), start_error="no heartbeat from udpin:...")
    app = app_for(engine)
    async with app.run_test(size=(80, 24)) as pilot:
        bar = app.main.alert_bar
        await wait_until_async(pilot, lambda: bar.has_class("-active"), what="alert shown")
        assert "ENGINE" in str(bar.render()) and "no heartbeat" in str(bar.render())
        await pilot.press("c", "enter")  # nothing to lock on: refused, no call
        await pilot.press("q")
        await wait_until_async(pilot, lambda: not app.is_running, what="exit")
    assert not engine.called("start_lock") and engine.called("close")


async def test_arm_is_not_offered_when_no_engine_runs(tmp_path: Path) -> None:
    """`a` with an engine that could not start: no arming question, a notice, no call."""
    engine = FakeEngine(FakeConfig(out_dir=tmp_path), start_error="no heartbeat from udpin:...")
    app = app_for(engine)
    async with app.run_test(size=(80, 24)) as pilot:
        bar = app.main.alert_bar
        await wait_until_async(pilot, lambda: bar.has_class("-active"), what="alert shown")
        await pilot.press("a")
        await pilot.pause(0.2)
        assert app.screen is app.main and not isinstance(app.screen, ConfirmScreen)
        notes = [n.message for n in app._notifications]
        assert any("not running" in n and "nothing to arm" in n for n in notes), notes
        await pilot.press("y")  # had a question been shown, this would have armed
        await pilot.press("q")
        await wait_until_async(pilot, lambda: not app.is_running, what="exit")
    assert not engine.called("arm") and not engine.called("disarm")


@pytest.mark.parametrize("answer,expected", [("y", True), ("n", False), ("escape", False)])
async def test_arm_asks_first(engine: FakeEngine, answer: str, expected: bool) -> None:
    app = app_for(engine)
    async with app.run_test(size=(80, 24)) as pilot:
        await ready(pilot, engine)
        await pilot.press("a")
        await wait_until_async(pilot, lambda: isinstance(app.screen, ConfirmScreen), what="confirm")
        assert not engine.called("arm")
        await pilot.press(answer)
        await wait_until_async(pilot, lambda: app.screen is app.main, what="back")
        if expected:
            await wait_until_async(pilot, lambda: engine.armed, what="armed")
            await settle(pilot, engine)
            await wait_until_async(pilot, lambda: app.main.snapshot.armed, what="armed shown")
            await pilot.press("a", "y")  # now it asks to disarm
            await wait_until_async(pilot, lambda: engine.called("disarm"), what="disarm")
    assert bool(engine.called("arm")) is expected


async def test_gains_edited_live(engine: FakeEngine) -> None:
    app = app_for(engine)
    async with app.run_test(size=(80, 24)) as pilot:
        await ready(pilot, engine)
        await pilot.press("g")
        await wait_until_async(pilot, lambda: isinstance(app.screen, GainsScreen), what="gains")
        field = app.screen.query_one("#y-kp")
        field.value = "3.75"
        app.screen.query_one("#r-ki").value = "12"
        await pilot.press("ctrl+s")
        await wait_until_async(pilot, lambda: engine.called("set_gains"), what="set_gains")
        await pilot.press("g")
        await wait_until_async(pilot, lambda: isinstance(app.screen, GainsScreen), what="gains")
        app.screen.query_one("#x-kp").value = "-1"  # refused, stays open
        await pilot.press("ctrl+s")
        await pilot.pause()
        assert isinstance(app.screen, GainsScreen)
    ((gains,),) = engine.called("set_gains")
    assert gains.y == AxisGains(3.75, engine.config.gains.y.ki)
    assert gains.r == AxisGains(engine.config.gains.r.kp, 12.0)
    assert gains.x == engine.config.gains.x and gains.z == engine.config.gains.z


async def test_choose_tracker_object_and_disturbance(engine: FakeEngine) -> None:
    app = app_for(engine)
    async with app.run_test(size=(80, 24)) as pilot:
        await ready(pilot, engine)
        await pilot.press("t")
        await wait_until_async(pilot, lambda: isinstance(app.screen, SetupScreen), what="setup")
        screen = app.screen
        names = [b.name for b in screen.query_one("#tracker").query("RadioButton")]
        assert names == ["boosting", "mil", "medianflow", "mosse", "tld", "kcf", "csrt", "truth"]
        await pilot.click("#tracker-mosse")
        await pilot.click("#object-l")
        await pilot.click("#dist-bubble")
        await pilot.press("ctrl+s")
        await wait_until_async(
            pilot, lambda: engine.called("set_experiment"), what="set_experiment"
        )
        await settle(pilot, engine)
        await wait_until_async(
            pilot,
            lambda: "bubble-disturb-l-mosse" in str(app.main.snapshot.recording),
            what="next name shown",
        )
    assert engine.called("set_tracker") == [("mosse",)]
    assert engine.called("set_experiment") == [("l", "bubble")]


async def test_truth_is_offered_with_the_simulator_only(tmp_path: Path) -> None:
    engine = FakeEngine(FakeConfig(out_dir=tmp_path, vehicle="udpin:0.0.0.0:14550"))
    app = app_for(engine)
    async with app.run_test(size=(80, 24)) as pilot:
        await ready(pilot, engine)
        await pilot.press("t")
        await wait_until_async(pilot, lambda: isinstance(app.screen, SetupScreen), what="setup")
        names = [b.name for b in app.screen.query_one("#tracker").query("RadioButton")]
        assert "truth" not in names and len(names) == 7


async def test_mode_is_chosen_from_a_list(engine: FakeEngine) -> None:
    app = app_for(engine)
    async with app.run_test(size=(80, 24)) as pilot:
        await ready(pilot, engine)
        await pilot.press("o")
        await wait_until_async(pilot, lambda: isinstance(app.screen, ModeScreen), what="modes")
        await wait_until_async(pilot, lambda: app.screen.query("OptionList"), what="list")
        await pilot.press("down", "down", "enter")  # from MANUAL: STABILIZE, ALT_HOLD
        await wait_until_async(pilot, lambda: engine.called("set_mode"), what="set_mode")
        await settle(pilot, engine)
        await wait_until_async(
            pilot,
            lambda: "ALT_HOLD" in app.main.vehicle.render_snapshot(app.main.snapshot).plain,
            what="mode shown",
        )
    assert engine.called("set_mode") == [("ALT_HOLD",)]


async def test_mark_and_help(engine: FakeEngine) -> None:
    app = app_for(engine)
    async with app.run_test(size=(80, 24)) as pilot:
        await ready(pilot, engine)
        await pilot.press("m", "m")
        await wait_until_async(pilot, lambda: len(engine.called("mark")) == 2, what="marks")
        await pilot.press("question_mark")
        await wait_until_async(pilot, lambda: isinstance(app.screen, HelpScreen), what="help")
        await pilot.press("escape")
        await wait_until_async(pilot, lambda: app.screen is app.main, what="back")
    assert engine.called("mark") == [("operator mark 1",), ("operator mark 2",)]


async def test_recordings_screen_lists_the_folder(engine: FakeEngine, tmp_path: Path) -> None:
    (tmp_path / "no-disturb-s-csrt.mcap").write_bytes(b"not really mcap")
    (tmp_path / "with-disturb-l-kcf-r2.mcap.part").write_bytes(b"x" * 2000)
    (tmp_path / "notes.txt").write_text("ignored")
    app = app_for(engine)
    async with app.run_test(size=(100, 30)) as pilot:
        await ready(pilot, engine)
        await pilot.press("r")
        await wait_until_async(pilot, lambda: isinstance(app.screen, RecordingsScreen), what="list")
        screen = app.screen
        await wait_until_async(pilot, lambda: screen.summarised == 2, what="summaries")
        table = screen.query_one("DataTable")
        rows = {table.get_row_at(i)[0]: table.get_row_at(i) for i in range(table.row_count)}
        assert set(rows) == {"no-disturb-s-csrt.mcap", "with-disturb-l-kcf-r2.mcap.part"}
        assert rows["with-disturb-l-kcf-r2.mcap.part"][1] == "with l kcf r2"
        assert rows["no-disturb-s-csrt.mcap"][6].startswith("unreadable")
        assert "unfinished" in rows["with-disturb-l-kcf-r2.mcap.part"][6]
        await pilot.press("escape")
        await wait_until_async(pilot, lambda: app.screen is app.main, what="back")


def test_fake_engine_matches_the_engine_api() -> None:
    import lockctl.engine as engine_mod

    api = [
        "start",
        "close",
        "snapshot",
        "latest_frame",
        "start_lock",
        "stop_lock",
        "estop",
        "arm",
        "disarm",
        "set_mode",
        "set_gains",
        "set_tracker",
        "set_experiment",
        "mark",
        "truth_box",
    ]
    for name in api:
        assert callable(getattr(engine_mod.Engine, name)), name
        assert callable(getattr(FakeEngine, name)), name
