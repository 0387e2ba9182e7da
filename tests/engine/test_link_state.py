"""LinkState's events in virtual time: every loss the heartbeat's age shows is reported
with its end, whichever thread looks first (no sleeping: an injected clock)."""

from __future__ import annotations

from typing import Any

from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from lockctl.link.state import LinkState

LOST = 2_000_000_000


def _heartbeat() -> Any:
    mav = mavlink2.MAVLink(None, srcSystem=1, srcComponent=1)
    msg = mav.heartbeat_encode(
        mavlink2.MAV_TYPE_SUBMARINE, mavlink2.MAV_AUTOPILOT_ARDUPILOTMEGA, 0, 19, 4
    )
    msg.pack(mav)
    return msg


def _state(now: list[int]) -> tuple[LinkState, list[str]]:
    events: list[str] = []
    rx = LinkState(
        lost_after_ns=LOST, monotonic=lambda: now[0], on_event=lambda k, d: events.append(k)
    )
    return rx, events


def test_a_heartbeat_after_a_loss_nobody_polled_reports_the_loss_and_its_end() -> None:
    """The reader thread polls for a loss only between frames (every 0.1 s when none come):
    the watchdog can see the link lost by the heartbeat's age and the next heartbeat can
    arrive before that poll (a CI failure: two link_lost, one link_restored)."""
    now = [1_000]
    rx, events = _state(now)
    rx.handle("HEARTBEAT", _heartbeat(), 0)
    now[0] += LOST + 50_000_000  # lost by the age; check_lost not called meanwhile
    assert not rx.link_ok()
    rx.handle("HEARTBEAT", _heartbeat(), 0)
    assert events == ["link_up", "link_lost", "link_restored"] and rx.link_ok()


def test_a_heartbeat_in_time_is_no_event_and_a_polled_loss_is_one() -> None:
    now = [1_000]
    rx, events = _state(now)
    rx.handle("HEARTBEAT", _heartbeat(), 0)
    now[0] += LOST - 1
    rx.handle("HEARTBEAT", _heartbeat(), 0)
    assert events == ["link_up"]
    now[0] += LOST
    rx.check_lost()
    rx.check_lost()
    rx.handle("HEARTBEAT", _heartbeat(), 0)
    assert events == ["link_up", "link_lost", "link_restored"]
