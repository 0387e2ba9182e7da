"""The preflight tells what a real ArduSub does (/work/shared/ardusub-sitl-reference.md,
measured on ArduPilot's ArduSub SITL 90700977c5): the failsafes judged together against
the simulator's model of them stepped in virtual time and against the reference's
figures; signing on the first serial port; the GCS sysid by the name the vehicle has;
another pilot seen only in the vehicle's RC_CHANNELS, over real UDP against `rovlock sim`
with a second ground station on the same vehicle whose MANUAL_CONTROL rovlock never sees."""

from __future__ import annotations

import json
import threading
import time
from typing import Any

import pytest
from pymavlink import mavutil

from lockctl.link.preflight import FAIL, OK, WARN, Measured, evaluate
from lockctl.link.preflight_rules import topside_loss
from lockctl.sim.ardusub import ArduSub, VehicleState
from tests.support.vehicle_cli import free_udp_port, rovlock

S = 1_000_000_000
LEVEL = VehicleState(yaw=0.0, yaw_rate=0.0, depth=1.0, climb_rate=0.0)
NEW_FIRMWARE = {
    "FS_PILOT_INPUT": 2.0,
    "FS_PILOT_TIMEOUT": 3.0,
    "FS_GCS_ENABLE": 2.0,
    "FS_GCS_TIMEOUT": 5.0,
    "FS_LEAK_ENABLE": 1.0,
    "JS_GAIN_DEFAULT": 0.5,
    "MAV_GCS_SYSID": 255.0,
    "BATT_MONITOR": 0.0,
}
CHECKED = Measured(
    mode="ALT_HOLD", heartbeat_hz=1.0, link_ok=True, round_trips_s=[0.002] * 5, pilot_gain=0.5
)


def _by_name(params: dict[str, float], m: Measured = CHECKED) -> dict[str, Any]:
    return {c.name: c for c in evaluate(params, m)}


def _topside_dies(params: dict[str, float]) -> tuple[float | None, bool]:
    """The simulated ArduSub with a thrust on when the topside's last MANUAL_CONTROL and
    heartbeat arrive at t = 0: (when it disarmed, s; whether the thrust was still on at
    15 s), in 5 ms steps of virtual time."""
    ap = ArduSub(params)
    ap.arm(LEVEL, 0)
    assert ap.set_mode("MANUAL", LEVEL)
    t0 = 10 * S
    ap.gcs_heartbeat(t0, sysid=255)
    ap.manual_control(0, 0, 800, 0, t0)  # heave up: a thrust that is not neutral
    disarmed = None
    for k in range(1, 3001):
        now = t0 + k * 5_000_000
        ap.output(LEVEL, 0.005, now)
        if not ap.armed and disarmed is None:
            disarmed = (now - t0) / S
    return disarmed, ap.armed and ap.pilot_command[2] == 800


@pytest.mark.parametrize(
    ("change", "reference_s", "status", "says"),
    [
        # FS_PILOT_TIMEOUT 3.0 -> disarm at 2.97 s; 1.0 -> 0.975 s (the reference)
        ({}, 2.97, WARN, "stays 3 s, then disarm"),
        ({"FS_PILOT_TIMEOUT": 1.0}, 0.975, OK, "stays 1 s, then disarm"),
        # FS_PILOT_INPUT 0, FS_GCS_ENABLE 2: the GCS failsafe disarms at 5.16 s
        ({"FS_PILOT_INPUT": 0}, 5.16, WARN, "disarms after 5 s"),
        # FS_PILOT_INPUT 0, FS_GCS_ENABLE 3: depth hold, the stale thrust still on at 15 s
        ({"FS_PILOT_INPUT": 0, "FS_GCS_ENABLE": 3}, None, FAIL, "the last command stays on"),
    ],
)
def test_the_failsafes_judged_together_say_what_the_vehicle_does(
    change: dict[str, float], reference_s: float | None, status: str, says: str
) -> None:
    params = {**NEW_FIRMWARE, **change}
    check = topside_loss(params)
    assert check.status == status and says in check.why, check
    disarmed, still_on = _topside_dies(params)
    if reference_s is None:
        assert disarmed is None and still_on  # as measured: never stops by itself
        assert _by_name(params)["FS_PILOT_INPUT"].status == FAIL
        assert _by_name(params)["FS_GCS_ENABLE"].status == WARN  # rated ok before
    else:
        assert disarmed is not None and abs(disarmed - reference_s) < 0.25, disarmed
    if change == {"FS_PILOT_INPUT": 0}:
        # before: "the last thrust stays on until someone disarms", a FAIL; it is 5 s
        pilot = _by_name(params)["FS_PILOT_INPUT"]
        assert pilot.status == WARN and "until someone disarms" not in pilot.why


def test_signing_and_the_gcs_sysid_say_what_the_vehicle_has() -> None:
    signed = Measured(**{**CHECKED.__dict__, "signing": True, "vehicle_signs": True})
    sign = _by_name(NEW_FIRMWARE, signed)["signing"]
    # an unsigned DO_SET_MODE on SITL's first serial port was obeyed with a key set
    assert sign.status == WARN and "first serial port" in sign.why
    assert "only key holders" not in sign.why
    new = _by_name(NEW_FIRMWARE)
    assert new["MAV_GCS_SYSID"].status == OK and "SYSID_MYGCS" not in new
    old = {k: v for k, v in NEW_FIRMWARE.items() if k != "MAV_GCS_SYSID"} | {"SYSID_MYGCS": 254}
    assert _by_name(old)["SYSID_MYGCS"].status == FAIL
    assert _by_name({"FS_PILOT_INPUT": 2})["MAV_GCS_SYSID"].status == WARN  # neither reported


def test_other_gcs_says_what_was_and_was_not_seen() -> None:
    def item(**kw: Any) -> Any:
        return _by_name(NEW_FIRMWARE, Measured(**{**CHECKED.__dict__, **kw}))["other_gcs"]

    unseen = item()  # no RC_CHANNELS: a pilot on another port would be invisible
    assert unseen.status == WARN and "another port" in unseen.why
    assert item(sticks=(6, 0, "")).status == OK
    other = item(sticks=(6, 2, "RC3 (throttle) 1620"))
    assert other.status == FAIL and "RC3 (throttle) 1620" in other.why
    assert item(other_gcs=True).status == FAIL


def _second_pilot(port: int, stop: threading.Event, z: int) -> None:
    """Another ground station (sysid 255) on the simulator's port, commanding heave."""
    conn = mavutil.mavlink_connection(
        f"udpout:127.0.0.1:{port}", source_system=255, source_component=190
    )
    while not stop.wait(0.04):
        conn.mav.heartbeat_send(6, 8, 0, 0, 4)
        conn.mav.manual_control_send(1, 0, 0, z, 0, 0)
    conn.close()


@pytest.mark.timeout(180)
def test_another_pilot_rovlock_cannot_see_is_found_in_the_vehicles_sticks() -> None:
    """`rovlock sim --mavlink udpin:...` takes two ground stations: rovlock's `vehicle
    --check` and a second pilot whose MANUAL_CONTROL rovlock's socket never receives
    (the simulator forwards none, as ArduSub). The check must say so from RC_CHANNELS."""
    import subprocess
    import sys

    from tests.support.vehicle_cli import ENV

    port = free_udp_port()
    sim = subprocess.Popen(
        [sys.executable, "-m", "lockctl", "sim", "--no-video", "--mavlink",
         f"udpin:127.0.0.1:{port}", "--status-every", "0"],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        env=ENV,
    )  # fmt: skip
    check = ("vehicle", "--vehicle", f"udpout:127.0.0.1:{port}", "--check", "--json")
    try:
        time.sleep(1.0)
        alone = json.loads(rovlock(*check, "--watch", "2.5", "--timeout", "30").stdout)
        stop = threading.Event()
        pilot = threading.Thread(target=_second_pilot, args=(port, stop, 700), daemon=True)
        pilot.start()
        try:
            time.sleep(0.5)
            res = rovlock(*check, "--watch", "2.5", "--timeout", "30")
        finally:
            stop.set()
            pilot.join(5)
    finally:
        sim.terminate()
        sim.wait(timeout=20)
    seen = {c["name"]: c for c in alone["checks"]}["other_gcs"]
    assert seen["status"] == OK and seen["value"].startswith("none in"), seen
    out = json.loads(res.stdout)
    other = {c["name"]: c for c in out["checks"]}["other_gcs"]
    assert other["status"] == FAIL, other
    assert "RC3 (throttle)" in other["why"] and "another pilot" in other["why"]
    assert out["other_gcs"] is False  # nothing on rovlock's own socket: the old "ok"
    assert res.returncode == 1  # a fail
