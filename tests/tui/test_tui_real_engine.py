"""The real app with the real Engine and the built-in simulator (real UDP on 127.0.0.1)."""

from __future__ import annotations

from pathlib import Path

from textual.widgets import DataTable

import lockctl.engine as engine_mod
from lockctl.tui.app import make_app
from lockctl.tui.screens.recordings import CAMERA_TOPICS
from recorder.naming import parse_name
from tests.support.wait import wait_until_async


def first_frame(app) -> bool:
    """A frame is shown; an engine that failed to start fails the test with its reason."""
    if app.main.local_alerts:
        raise AssertionError(f"engine did not start: {app.main.local_alerts}")
    return app.main.camera.frame_seq >= 0


async def test_real_engine_shows_frames_locks_records_and_quits_safely(tmp_path: Path) -> None:
    config = engine_mod.EngineConfig(vehicle="sim", out_dir=tmp_path, tracker="kcf")
    app = make_app(config)
    engine = app.engine
    assert isinstance(engine, engine_mod.Engine)
    async with app.run_test(size=(80, 24)) as pilot:
        camera = app.main.camera
        await wait_until_async(pilot, lambda: first_frame(app), timeout_s=40, what="first frame")
        first = camera.frame_seq
        await wait_until_async(
            pilot, lambda: camera.frame_seq > first, timeout_s=10, what="more frames"
        )
        assert camera.frame_size == (640, 480)
        assert app.main.snapshot.vehicle == "built-in simulator"
        await pilot.press("c", "enter")
        await wait_until_async(
            pilot, lambda: app.main.state in ("locked", "lost"), timeout_s=15, what="lock"
        )
        snap = app.main.snapshot
        assert snap.ref_box is not None and snap.recording
        name = snap.recording
        await wait_until_async(
            pilot, lambda: app.main.snapshot.rec_frames >= 10, timeout_s=15, what="frames recorded"
        )

        def shown() -> int:  # deviations drawn while locked (NaN while not)
            return sum(1 for v in app.main.telemetry.history("dx") if v == v)

        await wait_until_async(pilot, lambda: shown() >= 3, timeout_s=15, what="deviations shown")
        await pilot.press("q")  # quit during the lock
        await wait_until_async(pilot, lambda: not app.is_running, timeout_s=20, what="exit")
    assert engine.snapshot().state == "stopped"
    assert engine.snapshot().command == (0, 0, 500, 0)
    files = sorted(p.name for p in tmp_path.iterdir())
    assert files == [name]  # complete: renamed from .part, named by the scheme
    acq = parse_name(name)
    assert (acq.disturbance, acq.object, acq.tracker) == ("no", "s", "kcf")
    from recorder.read.reader import open_recording

    with open_recording(tmp_path / name) as rec:
        assert not rec.truncated
        frames = sum(rec.topics.get(t, ("", 0))[1] for t in CAMERA_TOPICS)
        assert frames >= 10


async def test_real_engine_choose_lock_stop_arm_and_estop(tmp_path: Path) -> None:
    config = engine_mod.EngineConfig(vehicle="sim", out_dir=tmp_path)
    app = make_app(config)
    engine = app.engine
    async with app.run_test(size=(100, 30)) as pilot:
        main = app.main
        await wait_until_async(pilot, lambda: first_frame(app), timeout_s=40, what="first frame")
        await pilot.press("t")  # the experiment: KCF, with disturbances (the sim runs them)
        await wait_until_async(pilot, lambda: app.screen.query("#tracker-kcf"), what="setup")
        await pilot.click("#tracker-kcf")
        await pilot.click("#dist-with")
        await pilot.press("ctrl+s")

        def chosen() -> bool:
            return (main.snapshot.tracker, main.snapshot.disturbance) == ("kcf", "with")

        await wait_until_async(pilot, chosen, timeout_s=10, what="experiment chosen")
        assert main.snapshot.recording == "with-disturb-s-kcf.mcap"
        await pilot.press("c", "shift+left", "shift+up", "enter")  # a box by keys
        await wait_until_async(
            pilot, lambda: main.state in ("locked", "lost"), timeout_s=15, what="lock"
        )
        assert main.snapshot.ref_box == (244.0, 184.0, 152.0, 112.0)

        def changing() -> bool:
            dx = {round(v, 1) for v in main.telemetry.history("dx") if v == v}
            cmd = [v for v in main.telemetry.command_history("y") if v == v and v != 0]
            return len(dx) >= 2 and bool(cmd)

        await wait_until_async(
            pilot, changing, timeout_s=20, what="deviations and commands changing"
        )
        await pilot.press("s")
        await wait_until_async(pilot, lambda: main.state == "idle", timeout_s=10, what="stopped")
        await wait_until_async(
            pilot,
            lambda: (tmp_path / "with-disturb-s-kcf.mcap").exists(),
            timeout_s=10,
            what="file finished",
        )
        await pilot.press("r")  # the recordings screen reads the finished file's summary
        await wait_until_async(
            pilot,
            lambda: getattr(app.screen, "summarised", 0) == 1,
            timeout_s=10,
            what="recording summary",
        )
        row = app.screen.query_one(DataTable).get_row_at(0)
        assert row[0] == "with-disturb-s-kcf.mcap" and row[6] == "complete" and int(row[5]) > 0
        await pilot.press("escape")
        await wait_until_async(pilot, lambda: app.screen is main, what="back")
        await pilot.press("a")
        await wait_until_async(pilot, lambda: app.screen.query("#yes"), what="confirm")
        await pilot.press("y")
        await wait_until_async(pilot, lambda: main.snapshot.armed, timeout_s=10, what="armed")
        await pilot.press("space")
        await wait_until_async(
            pilot, lambda: not main.snapshot.armed, timeout_s=10, what="disarmed"
        )
        assert main.snapshot.command == (0, 0, 500, 0)
        await pilot.press("q")
        await wait_until_async(pilot, lambda: not app.is_running, timeout_s=20, what="exit")
    assert engine.snapshot().state == "stopped"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["with-disturb-s-kcf.mcap"]
