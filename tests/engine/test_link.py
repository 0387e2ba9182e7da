"""VehicleLink against the fake ArduSub over real UDP on 127.0.0.1."""

from __future__ import annotations

import threading
import time

import pytest

from lockctl.core.control import NEUTRAL
from lockctl.errors import LockctlError
from lockctl.link.vehicle import VehicleLink, parse_url
from tests.support.wait import wait_until


def test_url_parsing() -> None:
    assert parse_url("udpin:0.0.0.0:14550") == ("udpin:0.0.0.0:14550", 115200)
    assert parse_url("udp:0.0.0.0:14550")[0] == "udpin:0.0.0.0:14550"
    assert parse_url("tcp:192.168.2.2:5760")[0] == "tcp:192.168.2.2:5760"
    assert parse_url("serial:/dev/ttyACM0:57600") == ("/dev/ttyACM0", 57600)
    for bad in ("udpin:0.0.0.0", "http://x", "udpin:host:99999", "", "serial:/dev/tty:fast"):
        with pytest.raises(LockctlError):
            parse_url(bad)


def test_unreachable_vehicle_is_one_clear_error() -> None:
    from tests.support.engine_fakes import free_udp_port

    link = VehicleLink(f"udpin:127.0.0.1:{free_udp_port()}")
    with pytest.raises(LockctlError, match="no heartbeat"):
        link.open(timeout_s=0.3)


def test_heartbeat_params_arm_mode_and_continuous_manual_control(fake) -> None:
    events: list[str] = []
    link = VehicleLink(fake.url, on_event=lambda k, d: events.append(k))
    link.open(timeout_s=3)
    try:
        assert link.link_ok() and "link_up" in events
        params = link.read_params(timeout_s=2)
        assert params["FS_PILOT_TIMEOUT"] == 3.0 and params["JS_GAIN_DEFAULT"] == 0.5
        link.arm()
        assert fake.armed
        link.set_mode("ALT_HOLD")
        assert fake.mode == 2 and link.status().mode == "ALT_HOLD"
        with pytest.raises(LockctlError, match="unknown mode"):
            link.set_mode("WARP")
        start = len(fake.manual)
        wait_until(lambda: len(fake.manual) > start + 25, 3, "25 MANUAL_CONTROL")
        times = [t for t, _ in fake.manual[start:]]
        gaps = [b - a for a, b in zip(times, times[1:], strict=False)]
        # continuous (25 Hz) and far inside FS_PILOT_TIMEOUT (3 s), even on a loaded machine
        assert max(gaps) < 0.5, max(gaps)
        assert len(gaps) / (times[-1] - times[0]) > 15
        assert all(cmd == NEUTRAL for _, cmd in fake.manual[start:])
    finally:
        link.close()


def test_command_falls_back_to_neutral_without_refresh(fake) -> None:
    link = VehicleLink(fake.url, command_ttl_ns=200_000_000)
    link.open(timeout_s=3)
    try:
        link.send_manual(300, 0, 500, 0)
        t_set = time.monotonic()
        wait_until(lambda: fake.manual and fake.manual[-1][0] > t_set + 0.4, 3, "0.4 s of commands")
        later = [cmd for t, cmd in fake.manual if t > t_set + 0.3]
        assert later and all(cmd == NEUTRAL for cmd in later)
        assert any(cmd == (300, 0, 500, 0) for t, cmd in fake.manual if t >= t_set)
    finally:
        link.close()


def _neutrals_after_thrust(fake) -> int:
    first = next(i for i, (_, c) in enumerate(fake.manual) if c != NEUTRAL)
    return sum(c == NEUTRAL for _, c in fake.manual[first:])


def test_close_sends_neutral_last(fake) -> None:
    link = VehicleLink(fake.url)
    link.open(timeout_s=3)
    link.send_manual(500, -200, 700, 100)
    wait_until(lambda: any(c != NEUTRAL for _, c in fake.manual), 2, "a thrust command")
    link.close()
    # the burst of three and the one after the threads stopped: all sent before close
    # returned, but the fake takes them one by one (the first alone was once seen as all)
    wait_until(lambda: _neutrals_after_thrust(fake) >= 4, 2, "close's four neutrals")
    n = len(fake.manual)
    time.sleep(max(0.3, 5 / link.manual_hz))  # a repeater still running would send 5+
    assert len(fake.manual) - n <= 1, fake.manual[n:]  # at most a repeat that raced close
    assert fake.manual[-1][1] == NEUTRAL


def test_a_repeat_that_raced_close_is_followed_by_neutral(fake) -> None:
    """The repeater reads the thrust command, then is held (preempted) before it sends it,
    while close sends its burst: the thrust goes out after the burst, and close's last
    neutral, after the threads stopped, must still be the vehicle's last command."""
    link = VehicleLink(fake.url, command_ttl_ns=10_000_000_000)  # repeats stay the thrust
    link.open(timeout_s=3)
    thrust = (500, -200, 700, 100)
    link.send_manual(*thrust)
    real_send, held = link.send_msg, threading.Event()

    def held_repeat(msg) -> None:
        repeat = threading.current_thread().name == "mav-tx"
        if repeat and msg.get_type() == "MANUAL_CONTROL" and msg.x == thrust[0]:
            if not held.is_set():
                held.set()
                time.sleep(0.2)  # close's burst goes out meanwhile
        real_send(msg)

    link.send_msg = held_repeat  # type: ignore[method-assign]
    wait_until(held.is_set, 2, "the repeater to hold a thrust repeat")
    link.close()

    def raced() -> bool:  # the held thrust arrived after a neutral of the burst
        cmds = [c for _, c in fake.manual]
        at = [i for i, c in enumerate(cmds) if c == thrust]
        return NEUTRAL in cmds[at[0] : at[-1]]

    wait_until(raced, 2, "the held thrust after close's burst")
    wait_until(lambda: fake.manual[-1][1] == NEUTRAL, 1, "a neutral after the raced thrust")


def test_link_lost_when_the_vehicle_goes_silent(fake) -> None:
    events: list[str] = []
    link = VehicleLink(fake.url, lost_after_ns=400_000_000, on_event=lambda k, d: events.append(k))
    link.open(timeout_s=3)
    try:
        fake.mute = True
        wait_until(lambda: "link_lost" in events, 3, "link_lost")
        assert not link.link_ok()
        fake.mute = False
        wait_until(lambda: "link_restored" in events, 3, "link_restored")
    finally:
        link.close()


def test_warns_about_another_gcs_sending_manual_control(fake) -> None:
    events: list[tuple[str, dict]] = []
    link = VehicleLink(fake.url, on_event=lambda k, d: events.append((k, d)))
    link.open(timeout_s=3)
    try:
        fake.conn.mav.send(fake.conn.mav.manual_control_encode(1, 0, 0, 500, 0, 0))
        wait_until(lambda: link.status().other_gcs, 2, "other GCS warning")
        assert any("another ground station" in str(d) for k, d in events if k == "info")
    finally:
        link.close()
