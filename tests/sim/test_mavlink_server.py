"""The ArduSub-like MAVLink endpoint over real UDP on 127.0.0.1, pymavlink as the ground station.

The plant behind the endpoint is the real physics (``lockctl.sim.physics.Vehicle``) stepped by
a thread at 200 Hz in wall-clock time, so these tests do not depend on the renderer.
"""

from __future__ import annotations

import hashlib
import os

os.environ.setdefault("MAVLINK20", "1")  # a MAVLink 2 ground station, whatever ran before

import math
import socket
import threading
import time
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest
from pymavlink import mavutil

from lockctl.errors import LockctlError
from lockctl.signing import load_signing_key
from lockctl.sim.ardusub import ArduSub, VehicleState
from lockctl.sim.mavlink_server import (
    MavlinkServer,
    Telemetry,
    parse_mavlink_url,
)
from lockctl.sim.physics import STANDARD, PoolLimits, Thrust, Vehicle
from lockctl.sim.physics import VehicleState as Pose
from tests.support.sim_gcs import command, wait_msg

DT = 0.005


def free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


class Plant:
    """ArduSub + physics in a thread, the way SimVehicle runs them (without the camera)."""

    def __init__(self, params: dict[str, float] | None = None) -> None:
        self.lock = threading.Lock()
        self.ap = ArduSub(params, boot_ns=time.monotonic_ns())
        start = Pose(0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
        self.body = Vehicle(STANDARD, start, PoolLimits(-10, 10, -10, 10, 0.2, 3.0), 0.2)
        self.thrust = Thrust()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    def state(self) -> VehicleState:
        s = self.body.state
        return VehicleState(s.yaw, s.r, s.z, -s.w, s.u, s.v)

    def telemetry(self) -> Telemetry:
        with self.lock:
            s = self.body.state
            return Telemetry(0.0, 0.0, s.yaw, 0.0, 0.0, s.r, self.state(), self.thrust.heave)

    def _run(self) -> None:
        next_t = time.monotonic()
        while not self._stop.is_set():
            with self.lock:
                self.thrust = self.ap.output(self.state(), DT, time.monotonic_ns())
                self.body.step(DT, self.thrust, _no_wrench(), (0.0, 0.0))
            next_t += DT
            pause = next_t - time.monotonic()
            if pause > 0:
                self._stop.wait(pause)  # wall-clock pacing of the simulation, not test logic

    def start(self) -> None:
        self._thread.start()

    def stop(self) -> None:
        self._stop.set()
        self._thread.join(2.0)


def _no_wrench():
    from lockctl.sim.physics import Wrench

    return Wrench()


@pytest.fixture
def rig() -> Iterator[Callable[..., tuple[Plant, MavlinkServer, mavutil.mavfile]]]:
    made: list[tuple[Plant, MavlinkServer, mavutil.mavfile]] = []

    def make(
        params: dict[str, float] | None = None,
        key: bytes | None = None,
        gcs_sysid: int = 255,
    ) -> tuple[Plant, MavlinkServer, mavutil.mavfile]:
        port = free_port()
        gcs = mavutil.mavlink_connection(
            f"udpin:127.0.0.1:{port}",
            source_system=gcs_sysid,
            source_component=190,
            dialect="ardupilotmega",
        )
        plant = Plant(params)
        server = MavlinkServer(
            f"udpout:127.0.0.1:{port}", plant.ap, plant.lock, plant.telemetry, signing_key=key
        )
        plant.start()
        server.start()
        made.append((plant, server, gcs))
        return plant, server, gcs

    yield make
    for plant, server, gcs in made:
        server.stop()
        plant.stop()
        gcs.close()


def send_for(gcs: mavutil.mavfile, seconds: float, x: int, y: int, z: int, r: int) -> None:
    """MANUAL_CONTROL at 20 Hz for a while, draining what arrives (like a ground station)."""
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        gcs.mav.manual_control_send(1, x, y, z, r, 0)
        gcs.recv_match(blocking=True, timeout=0.05)


def test_heartbeat_is_a_submarine_at_1hz(rig) -> None:
    _, _, gcs = rig()
    first = wait_msg(gcs, "HEARTBEAT")
    assert first is not None, "no heartbeat within 3 s"
    assert first.type == mavutil.mavlink.MAV_TYPE_SUBMARINE
    assert first.autopilot == mavutil.mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA
    assert first.custom_mode == 19  # ArduSub boots in MANUAL
    assert not first.base_mode & mavutil.mavlink.MAV_MODE_FLAG_SAFETY_ARMED
    t0 = time.monotonic()
    assert wait_msg(gcs, "HEARTBEAT") is not None
    assert wait_msg(gcs, "HEARTBEAT") is not None
    assert 1.4 < time.monotonic() - t0 < 2.6  # two more heartbeats take about 2 s
    assert first.get_srcSystem() == 1
    for kind in ("SYS_STATUS", "VFR_HUD", "SCALED_PRESSURE2", "GLOBAL_POSITION_INT"):
        assert wait_msg(gcs, kind) is not None, kind
    hud = wait_msg(gcs, "VFR_HUD")
    assert hud.alt == pytest.approx(-1.0, abs=0.1)  # 1 m deep


def test_attitude_rate_follows_set_message_interval(rig) -> None:
    _, _, gcs = rig()
    assert wait_msg(gcs, "HEARTBEAT") is not None
    ack = command(
        gcs,
        mavutil.mavlink.MAV_CMD_SET_MESSAGE_INTERVAL,
        mavutil.mavlink.MAVLINK_MSG_ID_ATTITUDE,
        20_000,
    )  # 50 Hz
    assert ack == mavutil.mavlink.MAV_RESULT_ACCEPTED

    def rate(seconds: float) -> float:
        wait_msg(gcs, "ATTITUDE")
        t0, n = time.monotonic(), 0
        while time.monotonic() - t0 < seconds:
            if gcs.recv_match(type="ATTITUDE", blocking=True, timeout=0.2) is not None:
                n += 1
        return n / seconds

    assert 35 <= rate(1.0) <= 60
    gcs.mav.request_data_stream_send(1, 1, mavutil.mavlink.MAV_DATA_STREAM_EXTRA1, 4, 1)
    assert 2 <= rate(1.0) <= 6


def gcs_to(server: MavlinkServer, sysid: int, key: bytes | None = None) -> mavutil.mavfile:
    """A second ground station that sends to the vehicle's own port (udpout)."""
    conn = mavutil.mavlink_connection(
        f"udpout:127.0.0.1:{server.port}", source_system=sysid, dialect="ardupilotmega"
    )
    if key is not None:
        conn.setup_signing(key, sign_outgoing=True)
    return conn


def test_arm_alt_hold_turn_and_foreign_sysid(rig) -> None:
    plant, server, gcs = rig()
    assert wait_msg(gcs, "HEARTBEAT") is not None
    assert command(gcs, mavutil.mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1) == 0
    assert wait_msg(gcs, "STATUSTEXT", cond=lambda m: "Arming" in m.text) is not None
    gcs.mav.set_mode_send(1, mavutil.mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 2)  # ALT_HOLD
    hb = wait_msg(gcs, "HEARTBEAT", cond=lambda m: m.custom_mode == 2)
    assert hb is not None and hb.base_mode & mavutil.mavlink.MAV_MODE_FLAG_SAFETY_ARMED
    yaw0, depth0 = plant.body.state.yaw, plant.body.state.z
    send_for(gcs, 1.5, 0, 0, 500, 500)  # asks 50.6 deg/s (stick 0.25 x 45 deg/s x ACRO_YAW_P)
    turned = math.degrees(plant.body.state.yaw - yaw0) % 360
    assert 40 < turned < 80, f"turned {turned:.1f} deg"
    assert abs(plant.body.state.z - depth0) < 0.15  # ALT_HOLD held the depth

    # sysid 200: ArduSub silently ignores its MANUAL_CONTROL (the GCS keeps the pilot alive)
    other = gcs_to(server, 200)
    try:
        yaw1 = plant.body.state.yaw
        end = time.monotonic() + 1.0
        while time.monotonic() < end:
            other.mav.manual_control_send(1, 1000, 0, 1000, 1000, 0)
            gcs.mav.manual_control_send(1, 0, 0, 500, 0, 0)
            # and our GCS sysid, but addressed to another vehicle
            gcs.mav.manual_control_send(7, 1000, 0, 1000, 1000, 0)
            gcs.recv_match(blocking=True, timeout=0.05)
        assert abs(math.degrees(plant.body.state.yaw - yaw1)) < 5.0
        assert abs(plant.body.state.u) < 0.05 and abs(plant.body.state.z - depth0) < 0.15
        assert plant.ap.armed
    finally:
        other.close()


def test_pilot_input_failsafe_disarms_after_the_timeout(rig) -> None:
    plant, _, gcs = rig()
    assert wait_msg(gcs, "HEARTBEAT") is not None
    gcs.mav.param_set_send(1, 1, b"FS_PILOT_TIMEOUT", 1.0, mavutil.mavlink.MAV_PARAM_TYPE_REAL32)
    pv = wait_msg(gcs, "PARAM_VALUE", cond=lambda m: m.param_id == "FS_PILOT_TIMEOUT")
    assert pv is not None and pv.param_value == pytest.approx(1.0)
    assert command(gcs, mavutil.mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1) == 0
    send_for(gcs, 0.5, 300, 0, 500, 0)
    last = time.monotonic()
    assert plant.ap.armed
    text = wait_msg(gcs, "STATUSTEXT", cond=lambda m: m.text == "Lost manual control")
    lost_after = time.monotonic() - last
    assert text is not None and text.severity == mavutil.mavlink.MAV_SEVERITY_CRITICAL
    assert 0.8 < lost_after < 2.5, lost_after  # never early; late only under heavy load
    hb = wait_msg(gcs, "HEARTBEAT")
    assert hb is not None and not hb.base_mode & mavutil.mavlink.MAV_MODE_FLAG_SAFETY_ARMED
    assert plant.ap.sticks()[:4] == (0.0, 0.0, 0.0, 0.0)  # neutral


def test_modes_by_command_and_disarm_ack(rig) -> None:
    plant, _, gcs = rig()
    assert wait_msg(gcs, "HEARTBEAT") is not None
    flag = mavutil.mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
    for number in (16, 2, 19, 0):
        assert command(gcs, mavutil.mavlink.MAV_CMD_DO_SET_MODE, flag, number) == 0
        assert plant.ap.mode == number
    assert wait_msg(gcs, "HEARTBEAT", cond=lambda m: m.custom_mode == 0)
    assert command(gcs, mavutil.mavlink.MAV_CMD_DO_SET_MODE, flag, 7) == (
        mavutil.mavlink.MAV_RESULT_FAILED
    )
    gcs.mav.set_mode_send(1, flag, 0)
    ack = wait_msg(gcs, "COMMAND_ACK", cond=lambda m: m.command == 11)  # SET_MODE's own ACK
    assert ack is not None and ack.result == 0
    assert command(gcs, mavutil.mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1) == 0
    assert command(gcs, mavutil.mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 0) == 0
    hb = wait_msg(gcs, "HEARTBEAT")
    assert hb.custom_mode == 0 and not hb.base_mode & mavutil.mavlink.MAV_MODE_FLAG_SAFETY_ARMED
    assert command(gcs, 31000) == mavutil.mavlink.MAV_RESULT_UNSUPPORTED


def test_parameters_read_by_name_index_and_list(rig) -> None:
    _, _, gcs = rig({"FS_PILOT_TIMEOUT": 2.5})
    assert wait_msg(gcs, "HEARTBEAT") is not None
    gcs.mav.param_request_read_send(1, 1, b"FS_PILOT_TIMEOUT", -1)
    pv = wait_msg(gcs, "PARAM_VALUE", cond=lambda m: m.param_id == "FS_PILOT_TIMEOUT")
    assert pv is not None and pv.param_value == pytest.approx(2.5)
    gcs.mav.param_request_read_send(1, 1, b"", pv.param_index)
    again = wait_msg(gcs, "PARAM_VALUE", cond=lambda m: m.param_index == pv.param_index)
    assert again is not None and again.param_id == "FS_PILOT_TIMEOUT"
    gcs.mav.param_request_list_send(1, 1)
    seen: dict[str, float] = {}
    deadline = time.monotonic() + 3.0
    while len(seen) < pv.param_count and time.monotonic() < deadline:
        m = gcs.recv_match(type="PARAM_VALUE", blocking=True, timeout=0.5)
        if m is not None:
            seen[m.param_id] = m.param_value
    assert len(seen) == pv.param_count
    assert seen["MAV_GCS_SYSID"] == 255 and seen["JS_GAIN_DEFAULT"] == pytest.approx(0.5)
    gain = wait_msg(gcs, "NAMED_VALUE_FLOAT", cond=lambda m: m.name == "PilotGain")
    assert gain is not None and gain.value == pytest.approx(0.5)


def test_signing_refuses_unsigned_commands(rig) -> None:
    key = bytes(range(32))
    plant, server, gcs = rig(key=key)
    gcs.setup_signing(key, sign_outgoing=True)
    hb = wait_msg(gcs, "HEARTBEAT")
    assert hb is not None and hb._signed  # the vehicle signs what it sends
    assert command(gcs, mavutil.mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1) == 0
    assert command(gcs, mavutil.mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 0) == 0
    unsigned = gcs_to(server, 255)
    wrong = gcs_to(server, 255, key=bytes(32))
    try:
        for conn in (unsigned, wrong):
            conn.mav.command_long_send(
                1, 1, mavutil.mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0
            )
        deadline = time.monotonic() + 1.0
        while server.refused < 2 and time.monotonic() < deadline:
            gcs.recv_match(blocking=True, timeout=0.05)
        assert server.refused >= 2
        assert not plant.ap.armed
    finally:
        unsigned.close()
        wrong.close()


@pytest.mark.parametrize(
    "url", ["udp://127.0.0.1:14550", "udpout:127.0.0.1", "tcp:127.0.0.1:5760", "udpout:h:99999"]
)
def test_bad_url_is_one_clear_error(url: str) -> None:
    with pytest.raises(LockctlError, match="bad MAVLink URL"):
        parse_mavlink_url(url)


def test_port_in_use_is_one_clear_error() -> None:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as taken:
        taken.bind(("127.0.0.1", 0))
        port = taken.getsockname()[1]
        plant = Plant()
        with pytest.raises(LockctlError, match="address in use"):
            MavlinkServer(f"udpin:127.0.0.1:{port}", plant.ap, plant.lock, plant.telemetry)


def test_udpin_answers_whoever_talks_to_it() -> None:
    plant = Plant()
    server = MavlinkServer("udpin:127.0.0.1:0", plant.ap, plant.lock, plant.telemetry)
    gcs = mavutil.mavlink_connection(f"udpout:127.0.0.1:{server.port}", source_system=255)
    server.start()
    try:
        gcs.mav.heartbeat_send(
            mavutil.mavlink.MAV_TYPE_GCS, mavutil.mavlink.MAV_AUTOPILOT_INVALID, 0, 0, 0
        )
        assert wait_msg(gcs, "HEARTBEAT", cond=lambda m: m.type == 12) is not None
        assert plant.ap.last_gcs_ns is not None  # the GCS heartbeat feeds the GCS failsafe
    finally:
        server.stop()
        gcs.close()


def test_key_file_formats(tmp_path: Path) -> None:
    """The simulator and the link read a key file with the one lockctl.signing reader:
    32 raw bytes, 64 hex digits, or a passphrase hashed with SHA-256 (as QGC does)."""
    raw = bytes(range(32))
    cases = {
        "raw.key": (raw, raw),
        "hex.key": ((raw.hex() + "\n").encode(), raw),
        "pass.key": (b"secret\n", hashlib.sha256(b"secret").digest()),
    }
    for name, (content, key) in cases.items():
        (tmp_path / name).write_bytes(content)
        assert load_signing_key(tmp_path / name) == key
    with pytest.raises(LockctlError):
        load_signing_key(tmp_path / "missing.key")


def test_axes_mean_what_they_mean_in_ardusub(rig) -> None:
    """MANUAL mode: x forward, y right, z > 500 up (body frame; NED w is + down)."""
    plant, _, gcs = rig()
    assert wait_msg(gcs, "HEARTBEAT") is not None
    assert command(gcs, mavutil.mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1) == 0
    send_for(gcs, 0.6, 1000, 0, 500, 0)
    s = plant.body.state
    assert s.u > 0.2 and abs(s.v) < 0.05 and abs(s.r) < 0.05
    send_for(gcs, 0.6, 0, 1000, 500, 0)
    s = plant.body.state
    assert s.v > 0.2
    send_for(gcs, 0.6, 0, 0, 1000, 0)
    assert plant.body.state.w < -0.1  # climbing
    send_for(gcs, 0.6, 0, 0, 0, 0)
    assert plant.body.state.w > 0.1  # z = 0 dives


def test_what_a_ground_station_asks_on_connect(rig) -> None:
    """AUTOPILOT_VERSION on request (QGroundControl and MAVProxy ask), an empty mission list,
    and an honest refusal for a message the simulator does not have."""
    _, _, gcs = rig()
    assert wait_msg(gcs, "HEARTBEAT") is not None
    request = mavutil.mavlink.MAV_CMD_REQUEST_MESSAGE
    assert command(gcs, request, mavutil.mavlink.MAVLINK_MSG_ID_AUTOPILOT_VERSION) == 0
    ver = wait_msg(gcs, "AUTOPILOT_VERSION")
    assert ver is not None and ver.flight_sw_version >> 24 == 4
    assert ver.capabilities & mavutil.mavlink.MAV_PROTOCOL_CAPABILITY_MAVLINK2
    assert command(gcs, request, 9999) == mavutil.mavlink.MAV_RESULT_UNSUPPORTED
    gcs.mav.mission_request_list_send(1, 1)
    count = wait_msg(gcs, "MISSION_COUNT")
    assert count is not None and count.count == 0
