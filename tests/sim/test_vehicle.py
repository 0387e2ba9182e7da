"""SimVehicle over real UDP on 127.0.0.1: the issue's ground-station test, video, signing with
the engine's own link, lifecycle and bad input.  The world is the real one (lockctl.sim.world)."""

from __future__ import annotations

import os

os.environ.setdefault("MAVLINK20", "1")  # a MAVLink 2 ground station, whatever ran before

import math
import socket
import time
from collections.abc import Callable, Iterator
from pathlib import Path

import numpy as np
import pytest
from pymavlink import mavutil

from lockctl.errors import LockctlError
from lockctl.sim.config import SimConfig
from lockctl.sim.vehicle import SimVehicle
from lockctl.video.sources import RtpH264Source, parse_sdp
from tests.support.sim_gcs import command, wait_msg

SMALL = SimConfig(width=320, height=240, fps=15.0)
ARMED = mavutil.mavlink.MAV_MODE_FLAG_SAFETY_ARMED


def free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@pytest.fixture
def sim() -> Iterator[Callable[..., tuple[SimVehicle, mavutil.mavfile]]]:
    made: list[tuple[SimVehicle, mavutil.mavfile]] = []

    def make(config: SimConfig = SMALL, **kw: object) -> tuple[SimVehicle, mavutil.mavfile]:
        port = free_port()
        gcs = mavutil.mavlink_connection(f"udpin:127.0.0.1:{port}", source_system=255)
        kw.setdefault("video", None)
        vehicle = SimVehicle(config, mavlink=f"udpout:127.0.0.1:{port}", **kw)  # type: ignore[arg-type]
        made.append((vehicle, gcs))
        vehicle.start()
        return vehicle, gcs

    yield make
    for vehicle, gcs in made:
        vehicle.stop()
        gcs.close()
        assert vehicle.error is None, vehicle.error


def pilot(
    gcs: mavutil.mavfile,
    seconds: float,
    x: int,
    y: int,
    z: int,
    r: int,
    other: mavutil.mavfile | None = None,
) -> None:
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        (other or gcs).mav.manual_control_send(1, x, y, z, r, 0)
        if other is not None:
            gcs.mav.manual_control_send(1, 0, 0, 500, 0, 0)  # our GCS keeps the pilot alive
        gcs.recv_match(blocking=True, timeout=0.05)


def yaw_deg(vehicle: SimVehicle) -> float:
    return math.degrees(vehicle.world.state.yaw)


def test_ground_station_flies_the_simulator(sim) -> None:
    """The issue's test: submarine heartbeat, arm, ALT_HOLD, r=+500 for 3 s turns it clearly,
    sysid 200 changes nothing, silence disarms after FS_PILOT_TIMEOUT."""
    vehicle, gcs = sim(params={"FS_PILOT_TIMEOUT": 1.0})
    hb = wait_msg(gcs, "HEARTBEAT")
    assert hb is not None and hb.type == mavutil.mavlink.MAV_TYPE_SUBMARINE
    assert hb.autopilot == mavutil.mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA
    pilot(gcs, 0.2, 0, 0, 500, 0)
    assert command(gcs, mavutil.mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1) == 0
    flag = mavutil.mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
    assert command(gcs, mavutil.mavlink.MAV_CMD_DO_SET_MODE, flag, 2) == 0
    hb = wait_msg(gcs, "HEARTBEAT", cond=lambda m: m.custom_mode == 2)
    assert hb is not None and hb.base_mode & ARMED
    yaw0, depth0 = yaw_deg(vehicle), vehicle.world.state.z
    pilot(gcs, 3.0, 0, 0, 500, 500)
    turned = (yaw_deg(vehicle) - yaw0) % 360
    assert 60 < turned < 300, f"turned {turned:.1f} deg"
    att = wait_msg(gcs, "ATTITUDE")
    assert att is not None and abs(math.degrees(att.yaw) - yaw_deg(vehicle)) % 360 < 10
    assert abs(vehicle.world.state.z - depth0) < 0.2  # ALT_HOLD

    other = mavutil.mavlink_connection(
        f"udpout:127.0.0.1:{vehicle.mavlink_port}", source_system=200
    )
    try:
        pilot(gcs, 0.5, 0, 0, 500, 0)  # let the turn stop
        yaw1, x1 = yaw_deg(vehicle), vehicle.world.state.x
        pilot(gcs, 1.0, 1000, 0, 1000, 1000, other=other)
        assert abs((yaw_deg(vehicle) - yaw1 + 180) % 360 - 180) < 5
        assert abs(vehicle.world.state.x - x1) < 0.1
    finally:
        other.close()

    silent_from = time.monotonic()
    lost = wait_msg(gcs, "STATUSTEXT", cond=lambda m: m.text == "Lost manual control")
    assert lost is not None
    assert 0.8 < time.monotonic() - silent_from < 2.5  # never early; late only under load
    hb = wait_msg(gcs, "HEARTBEAT")
    assert hb is not None and not hb.base_mode & ARMED


def test_video_frames_arrive_and_are_what_was_rendered() -> None:
    port = free_port()
    rendered: dict[int, np.ndarray] = {}
    vehicle = SimVehicle(
        SMALL,
        mavlink=f"udpout:127.0.0.1:{free_port()}",
        video=f"udp://127.0.0.1:{port}",
        on_frame=lambda seq, _t, img: rendered.__setitem__(seq, img.copy()),
    )
    p, pt, sprop = parse_sdp(vehicle.sdp)
    assert p == port and pt == 96
    src = RtpH264Source(port, host="127.0.0.1", payload_type=pt, sprop=sprop)
    src.open()
    got = []
    truths = []
    try:
        vehicle.start()
        deadline = time.monotonic() + 5.0
        while len(got) < 15 and time.monotonic() < deadline:
            f = src.read(0.2)
            if f is not None and f.frame_bgr is not None:
                got.append(f)
                truths.append(vehicle.frame_truth(f.rtp_ts))
    finally:
        vehicle.stop()
        src.close()
    assert vehicle.error is None
    assert len(got) == 15 and src.lost_packets == 0
    assert {(f.width, f.height) for f in got} == {(320, 240)}
    # frames are sent in order from the first; the decode is close to the rendered picture
    seq = got[-1].seq - 1
    err = np.abs(got[-1].frame_bgr.astype(int) - rendered[seq].astype(int)).mean()
    assert err < 8.0, err
    assert vehicle.stats["frames_sent"] >= 15
    # the truth of each received picture: rendered one frame period (1/15 s) apart, target seen
    assert all(t is not None for t in truths)
    gaps = {b.time_ns - a.time_ns for a, b in zip(truths, truths[1:], strict=False)}
    assert gaps == {SMALL.frame_period_ns}
    assert truths[0].box is not None and truths[0].visible
    assert vehicle.frame_truth(got[0].rtp_ts + 1) is None


def test_signed_link_from_the_engine(tmp_path: Path, sim) -> None:
    from lockctl.link.vehicle import VehicleLink

    key = tmp_path / "sim.key"
    key.write_text("correct horse battery staple\n")
    port = free_port()
    vehicle = SimVehicle(SMALL, mavlink=f"udpin:127.0.0.1:{port}", video=None, signing_key=key)
    vehicle.start()
    link = VehicleLink(f"udpout:127.0.0.1:{port}", signing_key=key)
    try:
        link.open(timeout_s=3.0)
        link.arm()
        assert vehicle.autopilot.armed
        link.set_mode("ALT_HOLD")
        assert vehicle.autopilot.mode_name == "ALT_HOLD"
        stranger = mavutil.mavlink_connection(f"udpout:127.0.0.1:{port}", source_system=255)
        stranger.mav.command_long_send(1, 1, 400, 0, 0, 0, 0, 0, 0, 0, 0)  # unsigned disarm
        deadline = time.monotonic() + 1.0
        while vehicle.stats["mavlink_refused"] == 0 and time.monotonic() < deadline:
            stranger.recv_match(blocking=True, timeout=0.05)
        stranger.close()
        assert vehicle.stats["mavlink_refused"] >= 1 and vehicle.autopilot.armed
    finally:
        link.close()
        vehicle.stop()


def test_stop_is_idempotent_and_frees_the_port() -> None:
    port = free_port()
    vehicle = SimVehicle(SMALL, mavlink=f"udpin:127.0.0.1:{port}", video=None)
    vehicle.start()
    deadline = time.monotonic() + 2.0
    while vehicle.clock() < 100_000_000 and time.monotonic() < deadline:
        time.sleep(0.01)
    assert vehicle.clock() >= 100_000_000  # virtual time runs
    vehicle.stop()
    vehicle.stop()
    t = vehicle.stats["time_ns"]
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", port))  # free again
    assert vehicle.stats["time_ns"] == t  # and nothing runs any more
    assert vehicle.truth() is not None


def test_bad_input_fails_before_anything_runs() -> None:
    with pytest.raises(LockctlError, match="bad MAVLink URL"):
        SimVehicle(SMALL, mavlink="udp://127.0.0.1:14550")
    with pytest.raises(LockctlError, match="bad video URL"):
        SimVehicle(SMALL, video="rtp://127.0.0.1:5600")
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as taken:
        taken.bind(("127.0.0.1", 0))
        url = f"udpin:127.0.0.1:{taken.getsockname()[1]}"
        with pytest.raises(LockctlError, match="address in use"):
            SimVehicle(SMALL, mavlink=url, video=None)
    vehicle = SimVehicle(SMALL, mavlink=f"udpin:127.0.0.1:{free_port()}", video=None)
    try:
        with pytest.raises(LockctlError, match="disturbance"):
            vehicle.set_disturbance("storm")
    finally:
        vehicle.stop()


def test_not_realtime_runs_ahead_of_the_wall_clock() -> None:
    vehicle = SimVehicle(
        SMALL, mavlink=f"udpin:127.0.0.1:{free_port()}", video=None, realtime=False
    )
    t0 = time.monotonic()
    vehicle.start()
    try:
        deadline = t0 + 3.0
        while vehicle.clock() < 2_000_000_000 and time.monotonic() < deadline:
            time.sleep(0.01)
        wall = time.monotonic() - t0
    finally:
        vehicle.stop()
    assert vehicle.error is None
    assert vehicle.clock() >= 2_000_000_000 and wall < 2.0  # faster than real time
    assert vehicle.frames_rendered == 0  # no video, nobody watching: nothing rendered
