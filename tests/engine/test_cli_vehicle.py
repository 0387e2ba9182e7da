"""`rovlock vehicle` against the fake ArduSub and against `rovlock sim` (loopback UDP)."""

from __future__ import annotations

import json

import pytest

from lockctl.core.control import NEUTRAL
from tests.support.vehicle_cli import free_udp_port, rovlock, sim_vehicle


def test_status_arm_and_mode_against_the_fake(fake) -> None:
    res = rovlock(
        "vehicle", "--vehicle", fake.url, "--mode", "ALT_HOLD", "--arm", "--json", "--watch", "1.2"
    )
    assert res.returncode == 0, res.stderr
    out = json.loads(res.stdout)
    assert out["type"] == "SUBMARINE" and out["autopilot"] == "ARDUPILOTMEGA"
    assert out["mode"] == "ALT_HOLD" and out["armed"] is True and fake.armed
    assert out["params"]["FS_PILOT_TIMEOUT"] == 3.0 and out["params"]["JS_GAIN_DEFAULT"] == 0.5
    assert out["yaw_rad"] == pytest.approx(0.1, abs=1e-6)
    assert [a["action"] for a in out["actions"]] == ["mode", "arm"]
    assert all(a["ok"] for a in out["actions"])
    assert fake.manual and all(cmd == NEUTRAL for _, cmd in fake.manual)


def test_against_the_simulator() -> None:
    with sim_vehicle() as url:
        res = rovlock(
            "vehicle",
            "--vehicle",
            url,
            "--timeout",
            "30",
            "--mode",
            "STABILIZE",
            "--json",
        )
    assert res.returncode == 0, res.stderr
    out = json.loads(res.stdout)
    assert out["type"] == "SUBMARINE" and out["mode"] == "STABILIZE" and not out["armed"]
    assert out["heartbeat_hz"] > 0.5 and out["depth_m"] is not None
    assert {"FS_PILOT_TIMEOUT", "FS_PILOT_INPUT", "JS_GAIN"} <= set(out["params"])


def test_unreachable_and_bad_input_are_one_line() -> None:
    for args, match in (
        (["--vehicle", f"udpin:127.0.0.1:{free_udp_port()}", "--timeout", "0.5"], "no heartbeat"),
        (["--vehicle", "bogus"], "malformed vehicle URL"),
        (["--arm", "--disarm"], "choose one"),
    ):
        res = rovlock("vehicle", *args)
        assert res.returncode == 2, res.stderr
        assert len(res.stderr.strip().splitlines()) == 1 and match in res.stderr


def test_signing_against_the_simulator(tmp_path) -> None:
    key = tmp_path / "key.txt"
    key.write_text("a passphrase both sides know\n")
    with sim_vehicle("--signing-key", str(key)) as url:
        signed = rovlock(
            "vehicle",
            "--vehicle",
            url,
            "--timeout",
            "30",
            "--watch",
            "0",
            "--signing-key",
            str(key),
            "--mode",
            "ALT_HOLD",
            "--json",
        )
        unsigned = rovlock(
            "vehicle",
            "--vehicle",
            url,
            "--timeout",
            "10",
            "--watch",
            "0",
            "--mode",
            "POSHOLD",
            "--json",
        )
    assert signed.returncode == 0, signed.stderr
    assert json.loads(signed.stdout)["mode"] == "ALT_HOLD"
    assert unsigned.returncode == 2 and "signs its MAVLink" in unsigned.stderr
    assert len(unsigned.stderr.strip().splitlines()) == 1
