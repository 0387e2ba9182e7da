"""`rovlock live` against faults found with a real ArduSub: the real app (Pilot), the real
Engine, `rovlock sim` as the vehicle over loopback UDP."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import pytest

from lockctl.cli.live import build_config
from lockctl.cli.main import build_parser
from lockctl.tui.app import make_app
from tests.support.vehicle_cli import free_udp_port, rovlock, sim_vehicle
from tests.support.wait import wait_until_async


@pytest.fixture
def signing_sim(tmp_path: Path) -> Iterator[tuple[str, Path]]:
    """`rovlock sim` with MAVLink 2 signing on, sending to a free port: (url, key file)."""
    key = tmp_path / "key.txt"
    key.write_text("the pool's passphrase\n")
    with sim_vehicle("--signing-key", str(key)) as url:
        yield url, key


def live_app(tmp_path: Path, *argv: str):
    """The app exactly as `rovlock live ARGV` builds it."""
    args = build_parser().parse_args(["live", "--out", str(tmp_path / "rec"), *argv])
    return make_app(build_config(args), graphics="halfblock")


async def test_live_with_the_vehicles_signing_key_connects(signing_sim, tmp_path: Path) -> None:
    url, key = signing_sim
    video = f"rtp://127.0.0.1:{free_udp_port()}"
    app = live_app(tmp_path, "--vehicle", url, "--video", video, "--signing-key", str(key))
    assert app.engine.config.signing_key == key
    async with app.run_test(size=(80, 24)) as pilot:
        await wait_until_async(
            pilot, lambda: app.started or app.main.local_alerts, timeout_s=40, what="engine started"
        )
        assert app.started, app.main.local_alerts
        assert app.engine.link.vehicle_signs and app.engine.link.link_ok()
        await pilot.press("q")
        await wait_until_async(pilot, lambda: not app.is_running, timeout_s=20, what="exit")


async def test_live_without_the_key_is_refused_as_lock_refuses(signing_sim, tmp_path: Path) -> None:
    url, _ = signing_sim
    video = f"rtp://127.0.0.1:{free_udp_port()}"
    app = live_app(tmp_path, "--vehicle", url, "--video", video)
    async with app.run_test(size=(80, 24)) as pilot:
        await wait_until_async(
            pilot, lambda: app.main.local_alerts, timeout_s=40, what="the refusal"
        )
        alert = " ".join(app.main.local_alerts)
        # the very words `rovlock lock` ends with for the same vehicle
        assert f"the vehicle at {url} signs its MAVLink: give its signing key" in alert
        assert not app.started
        await pilot.press("q")
        await wait_until_async(pilot, lambda: not app.is_running, timeout_s=20, what="exit")


def test_live_with_an_unreadable_key_is_one_line_before_the_ui(tmp_path: Path) -> None:
    res = rovlock("live", "--signing-key", str(tmp_path / "missing.key"), "--out", str(tmp_path))
    assert res.returncode == 2
    assert res.stderr.strip().splitlines() == [
        f"rovlock live: error: signing key {tmp_path / 'missing.key'}: No such file or directory"
    ]


def _panel_text(app) -> str:
    from lockctl.tui.widgets.recording_panel import RecordingPanel

    return RecordingPanel.render_snapshot(app.main.snapshot).plain


async def test_after_a_lock_the_panel_shows_the_name_the_next_lock_uses(tmp_path: Path) -> None:
    """The real app on the real Engine and simulator: lock, stop, and the recording panel's
    "next" is the -r2 the next lock writes, not the file just finished."""
    app = live_app(tmp_path, "--tracker", "mosse")
    out = tmp_path / "rec"
    async with app.run_test(size=(100, 30)) as pilot:
        main = app.main
        await wait_until_async(
            pilot,
            lambda: main.camera.frame_seq >= 0 or main.local_alerts,
            timeout_s=40,
            what="first frame",
        )
        assert not main.local_alerts, main.local_alerts
        assert "next no-disturb-s-mosse.mcap" in _panel_text(app)
        await pilot.press("c", "enter")
        await wait_until_async(
            pilot, lambda: main.state in ("locked", "lost"), timeout_s=15, what="lock"
        )
        await wait_until_async(
            pilot, lambda: main.snapshot.rec_frames >= 5, timeout_s=15, what="frames"
        )
        assert "REC" in _panel_text(app) and "no-disturb-s-mosse.mcap" in _panel_text(app)
        await pilot.press("s")
        await wait_until_async(
            pilot,
            lambda: (out / "no-disturb-s-mosse.mcap").exists(),
            timeout_s=15,
            what="file finished",
        )
        await wait_until_async(
            pilot,
            lambda: main.snapshot.recording == "no-disturb-s-mosse-r2.mcap",
            timeout_s=5,
            what="the next name",
        )
        assert "next no-disturb-s-mosse-r2.mcap" in _panel_text(app)
        await pilot.press("c", "enter")  # and the next lock really writes that name
        await wait_until_async(
            pilot, lambda: main.state in ("locked", "lost"), timeout_s=15, what="relock"
        )
        assert main.snapshot.recording == "no-disturb-s-mosse-r2.mcap"
        await pilot.press("q")
        await wait_until_async(pilot, lambda: not app.is_running, timeout_s=20, what="exit")
    assert sorted(p.name for p in out.iterdir()) == [
        "no-disturb-s-mosse-r2.mcap",
        "no-disturb-s-mosse.mcap",
    ]
