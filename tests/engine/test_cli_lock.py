"""`rovlock lock` as a subprocess against the fake ArduSub and camera (loopback UDP)."""

from __future__ import annotations

import json
import signal
import subprocess
import time
from pathlib import Path

import pytest

from lockctl.core.control import NEUTRAL
from recorder.read.reader import open_recording
from recorder.records import TrackRecord
from tests.support.cli import ENV, rovlock_argv
from tests.support.wait import wait_until


@pytest.mark.parametrize("sig", [signal.SIGTERM])  # SIGINT and SIGHUP share the handler
def test_signal_mid_session_sends_neutral_and_finishes_the_file(
    fake, camera, tmp_path, sig
) -> None:
    box = ",".join(f"{v:g}" for v in camera.box)
    proc = subprocess.Popen(
        rovlock_argv(
            "lock",
            "--vehicle",
            fake.url,
            "--video",
            camera.url,
            "--box",
            box,
            "--tracker",
            "kcf",
            "--object",
            "l",
            "--duration",
            "60",
            "--out",
            str(tmp_path),
            "--json",
            "--status-every",
            "0.5",
        ),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=ENV,
    )
    try:
        wait_until(lambda: (tmp_path / "no-disturb-l-kcf.mcap.part").exists(), 20, "recording")
        camera.offset = (10, 0)
        wait_until(lambda: any(c != NEUTRAL for _, c in fake.manual[-5:]), 10, "thrust")
        proc.send_signal(sig)
        out, err = proc.communicate(timeout=20)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 128 + sig, err
    t_end = time.monotonic()
    wait_until(lambda: fake.manual and fake.manual[-1][0] < t_end, 1, "quiet link")
    assert fake.manual[-1][1] == NEUTRAL
    summary = json.loads(out)
    assert summary["stopped_by"] == sig.name and summary["fail"] is False
    assert summary["frames"] > 0 and summary["processed"] > 0
    video = summary["video"]  # the RTP receive counters (a clean loopback link)
    assert video["received"] > 0 and video["units"] > 0 and video["lost"] == 0
    path = Path(summary["file"])
    assert path == tmp_path / "no-disturb-l-kcf.mcap" and path.exists()
    assert not (tmp_path / "no-disturb-l-kcf.mcap.part").exists()
    with open_recording(path) as rec:
        assert not rec.truncated
        tracks = [r for r in rec.records(["/lock/track"]) if isinstance(r, TrackRecord)]
        assert len(tracks) == summary["processed"]
        assert rec.metadata["acquisition"]["object"] == "l"
    assert "locked on" in err and "state" not in out


@pytest.mark.parametrize(
    ("args", "match"),
    [
        (["--tracker", "nope"], "unknown tracker"),
        (["--vehicle", "udpin:nowhere"], "malformed vehicle URL"),
        (["--vehicle", "udpin:127.0.0.1:9", "--box", "1,2,3"], "x,y,w,h"),
        (["--vehicle", "udpin:127.0.0.1:9"], "--roi"),
        (["--duration", "-1"], "duration"),
    ],
)
def test_bad_input_is_one_line_and_exit_2(args: list[str], match: str, tmp_path) -> None:
    res = subprocess.run(
        rovlock_argv("lock", "--out", str(tmp_path), *args),
        capture_output=True,
        text=True,
        timeout=30,
        env=ENV,
    )
    assert res.returncode == 2, res.stderr
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and match in lines[0] and "Traceback" not in res.stderr


def test_unreachable_vehicle_is_one_line_and_no_file(tmp_path) -> None:
    from tests.support.engine_fakes import free_udp_port

    res = subprocess.run(
        rovlock_argv(
            "lock",
            "--vehicle",
            f"udpin:127.0.0.1:{free_udp_port()}",
            "--video",
            f"rtp://127.0.0.1:{free_udp_port()}",
            "--box",
            "10,10,50,50",
            "--out",
            str(tmp_path),
            "--link-timeout",
            "1",
        ),
        capture_output=True,
        text=True,
        timeout=30,
        env=ENV,
    )
    assert res.returncode == 2 and "no heartbeat" in res.stderr
    assert len(res.stderr.strip().splitlines()) == 1 and list(tmp_path.iterdir()) == []


def test_a_box_outside_the_frame_is_one_line_and_no_thrust(fake, camera, tmp_path) -> None:
    res = subprocess.run(
        rovlock_argv(
            "lock",
            "--vehicle",
            fake.url,
            "--video",
            camera.url,
            "--box",
            "300,200,100,100",
            "--tracker",
            "csrt",
            "--out",
            str(tmp_path),
        ),
        capture_output=True,
        text=True,
        timeout=60,
        env=ENV,
    )
    assert res.returncode == 2 and "not inside the 320x240 camera frame" in res.stderr
    assert len(res.stderr.strip().splitlines()) == 1
    assert fake.manual and all(cmd == NEUTRAL for _, cmd in fake.manual)
    assert list(tmp_path.iterdir()) == []
