"""`rovlock lock --arm` disarms the vehicle at its end, neutral first, unless `--stay-armed`.

The vehicle is `rovlock sim` in its own process over loopback UDP, its own failsafes off
(FS_PILOT_INPUT 0, FS_GCS_ENABLE 0), so that nothing but rovlock can disarm it: after the
session `rovlock vehicle` (which sends only neutral) reads the heartbeat's armed flag.  The
campaign: ArduSub stays armed after a normal end until its own failsafe fires (2.9 s; with
FS_PILOT_INPUT 0 never, but for the GCS failsafe).
"""

from __future__ import annotations

import json
import subprocess
import sys
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from lockctl.core.control import NEUTRAL
from recorder.read.reader import open_recording
from recorder.records import EventRecord, MavlinkRecord
from tests.support.vehicle_cli import ENV, free_udp_port, rovlock

BOX = "261,182,118,118"  # the structure at the simulator's start pose (640x480)


@contextmanager
def _sim() -> Iterator[tuple[str, str]]:
    port, vport = free_udp_port(), free_udp_port()
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "lockctl",
            "sim",
            "--mavlink",
            f"udpout:127.0.0.1:{port}",
            "--video",
            f"udp://127.0.0.1:{vport}",
            "--param",
            "FS_PILOT_INPUT=0",
            "--param",
            "FS_GCS_ENABLE=0",
            "--status-every",
            "0",
        ],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        env=ENV,
    )
    try:
        yield f"udpin:127.0.0.1:{port}", f"rtp://127.0.0.1:{vport}"
    finally:
        proc.terminate()
        proc.wait(timeout=20)


def _armed(url: str) -> bool:
    res = rovlock("vehicle", "--vehicle", url, "--watch", "0.5", "--json", timeout=60)
    assert res.returncode == 0, res.stderr
    return bool(json.loads(res.stdout)["armed"])


def _session(url: str, video: str, out: Path, *extra: str) -> dict:
    res = rovlock(
        "lock",
        "--vehicle",
        url,
        "--video",
        video,
        "--box",
        BOX,
        "--tracker",
        "kcf",
        "--mode",
        "ALT_HOLD",
        "--arm",
        "--force",  # FS_PILOT_INPUT 0 fails the preflight: exactly the case
        "--duration",
        "1.5",
        "--out",
        str(out),
        "--json",
        "--status-every",
        "0",
        *extra,
        timeout=120,
    )
    assert res.returncode == 0, res.stderr
    return json.loads(res.stdout)


def _manual(rec: MavlinkRecord) -> tuple[int, int, int, int] | None:
    if not rec.outgoing or rec.msgname != "MANUAL_CONTROL":
        return None
    msg = mavlink2.MAVLink(None).decode(bytearray(rec.data))
    return (msg.x, msg.y, msg.z, msg.r)


def test_lock_arm_disarms_at_its_end_neutral_first_unless_stay_armed(tmp_path) -> None:
    with _sim() as (url, video):
        summary = _session(url, video, tmp_path / "a")
        assert summary["disarmed_at_end"] is True, summary
        assert _armed(url) is False
        with open_recording(summary["file"]) as rec:
            recs = list(rec.records(["/lock/event", "/vehicle/mavlink"]))
        ev = [r for r in recs if isinstance(r, EventRecord)]
        disarm = next(r for r in ev if r.kind == "disarm")
        # neutral first: every MANUAL_CONTROL sent from the disarm request on is neutral,
        # and the last one before it too
        sent = [(r.stamp_ns, m) for r in recs if isinstance(r, MavlinkRecord) and (m := _manual(r))]
        before = [m for t, m in sent if t <= disarm.stamp_ns]
        assert before and before[-1] == tuple(NEUTRAL)
        assert all(m == tuple(NEUTRAL) for t, m in sent if t >= disarm.stamp_ns)

        summary = _session(url, video, tmp_path / "b", "--stay-armed")
        assert summary["disarmed_at_end"] is False
        assert _armed(url) is True  # as asked: no failsafe of its own will disarm it
