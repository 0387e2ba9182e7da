"""The engine's failsafes and the operator's stops do not wait for a plugin tracker: with an
update that never returns (a deadline of 30 s, so it is still under way), the watchdog
(its own thread) still fails the lock on a lost link, and e-stop and close are quick.
The real engine against the real simulator over loopback UDP."""

from __future__ import annotations

import time
from pathlib import Path

import pytest

from lockctl.engine import Engine, EngineConfig
from recorder.read.reader import open_recording


def _wait(cond, timeout: float, what: str) -> None:
    end = time.monotonic() + timeout
    while not cond():
        if time.monotonic() > end:
            raise AssertionError(f"timed out waiting for {what}")
        time.sleep(0.02)


def _hung_engine(out: Path) -> Engine:
    from lockctl.trackers.registry import tracker_name

    name = tracker_name("hostile_updates:Blocks")  # as `lock --tracker` resolves it
    out.mkdir()
    cfg = EngineConfig(vehicle="sim", out_dir=out, tracker=name, tracker_deadline_s=30.0)
    eng = Engine(cfg)
    eng.start()
    eng.set_mode("ALT_HOLD")
    eng.arm()
    _wait(lambda: eng.truth_box() is not None and eng.latest_frame(), 60, "the target")
    eng.start_lock(eng.truth_box())
    # the plugin holds 3 updates, then its 4th never returns (30 fps: 0.2 s is plenty)
    _wait(lambda: eng.core.run is not None and eng.core.run.tracker.updates >= 4, 30, "hang")
    time.sleep(0.3)
    assert eng.state == "locked"  # still inside the update, 30 s from its deadline
    return eng


@pytest.mark.timeout(300)
def test_the_watchdog_acts_while_a_plugin_update_hangs(plugin_env, tmp_path) -> None:
    eng = _hung_engine(tmp_path / "a")
    try:
        eng.sim.call("mavlink.stop")  # the vehicle's heartbeats stop
        t0 = time.monotonic()
        _wait(lambda: "LINK LOST" in eng.snapshot().alerts, 5, "LINK LOST")
        assert time.monotonic() - t0 < 2.0 + 1.0  # the link's 2 s, then one watchdog tick
        # the watchdog cancelled the plugin's update to fail the lock at once
        _wait(lambda: eng.state == "lost", 2, "the lock failed by the watchdog")
    finally:
        t1 = time.monotonic()
        eng.close()
        assert time.monotonic() - t1 < 4.0  # (joins the threads and the simulator)
    assert eng.recording is not None and eng.recording.final is not None
    with open_recording(eng.recording.final) as rec:
        lost = [r for r in rec.records(["/lock/event"]) if r.kind == "track_lost"]
    assert len(lost) == 1 and "the link_lost failsafe" in lost[0].detail


@pytest.mark.timeout(300)
def test_estop_and_close_do_not_wait_for_a_hung_plugin(plugin_env, tmp_path) -> None:
    eng = _hung_engine(tmp_path / "b")
    try:
        t0 = time.monotonic()
        eng.estop()
        took = time.monotonic() - t0
        assert took < 0.2 + 0.5 + 2.5, took  # 0.2 s, the cancel, the vehicle's disarm ack
        assert eng.state == "stopped"
        _wait(lambda: not eng.snapshot().armed, 3, "disarmed (the next heartbeat says so)")
    finally:
        eng.close()
    assert eng.recording is not None and eng.recording.final is not None
    with open_recording(eng.recording.final) as rec:
        kinds = [r.kind for r in rec.records(["/lock/event"])]
    assert "track_lost" in kinds and "estop" in kinds
