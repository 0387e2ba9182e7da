"""ArduSub's logic without I/O: gains, GCS filtering, modes, the pilot-input failsafe."""

from __future__ import annotations

import math

import pytest

from lockctl.errors import LockctlError
from lockctl.sim.ardusub import MODES, ArduSub, VehicleState

S = 1_000_000_000
LEVEL = VehicleState(yaw=0.0, yaw_rate=0.0, depth=1.0, climb_rate=0.0)


def armed(params: dict[str, float] | None = None, mode: str = "MANUAL") -> ArduSub:
    ap = ArduSub(params)
    ap.arm(LEVEL, 0)
    assert ap.set_mode(mode, LEVEL)
    ap.manual_control(0, 0, 500, 0, 0)
    return ap


def test_defaults_are_ardusubs() -> None:
    ap = ArduSub()
    assert ap.mode == MODES["MANUAL"] and not ap.armed
    assert ap.params["MAV_GCS_SYSID"] == 255 and ap.params["FS_PILOT_TIMEOUT"] == 3.0
    assert ap.gain == 0.5
    with pytest.raises(LockctlError, match="NOPE"):
        ArduSub({"NOPE": 1})


@pytest.mark.parametrize(
    ("gain", "stick", "expected"),
    [(0.5, 1000, 0.4 * 0.5 * 1000 / 400), (1.0, 1000, 1.0), (0.25, -1000, -0.25), (0.5, 0, 0.0)],
)
def test_js_gain_scales_the_sticks(gain: float, stick: int, expected: float) -> None:
    ap = armed({"JS_GAIN_DEFAULT": gain, "JS_GAIN_MIN": 0.1})
    ap.manual_control(stick, stick, 500, stick, 1)
    s = ap.sticks()
    assert s.forward == pytest.approx(expected, abs=1e-3)
    assert s.lateral == pytest.approx(expected, abs=1e-3)
    assert s.yaw == pytest.approx(expected, abs=1e-3)
    t = ap.output(LEVEL, 0.005, 2)
    assert (t.surge, t.sway, t.yaw) == pytest.approx((expected,) * 3, abs=1e-3)
    assert t.heave == 0.0  # z = 500 is neutral


def test_throttle_axis_500_neutral_0_dives() -> None:
    ap = armed()
    ap.manual_control(0, 0, 1000, 0, 1)
    up = ap.output(LEVEL, 0.005, 2).heave
    ap.manual_control(0, 0, 0, 0, 3)
    down = ap.output(LEVEL, 0.005, 4).heave
    # z spans 800 * gain PWM over 0..1000 (joystick.cpp): +-200 us at gain 0.5 = half thrust
    assert up == pytest.approx(0.5) and down == pytest.approx(-0.5)


def test_gain_is_clamped_between_min_and_max() -> None:
    ap = ArduSub({"JS_GAIN_DEFAULT": 1.0, "JS_GAIN_MAX": 0.6})
    assert ap.gain == pytest.approx(0.6)
    assert ap.set_param("JS_GAIN_DEFAULT", 0.1) and ap.gain == pytest.approx(0.25)  # JS_GAIN_MIN


def test_manual_control_only_from_the_gcs_for_us() -> None:
    ap = armed()
    assert not ap.manual_control(1000, 0, 500, 0, 1, sysid=200)
    assert not ap.manual_control(1000, 0, 500, 0, 1, sysid=255, target=2)
    assert ap.output(LEVEL, 0.005, 2).surge == 0.0
    assert ap.set_param("MAV_GCS_SYSID", 200)
    assert ap.manual_control(1000, 0, 500, 0, 3, sysid=200)
    assert ap.output(LEVEL, 0.005, 4).surge > 0.0


def test_disarmed_gives_no_thrust() -> None:
    ap = armed()
    ap.manual_control(1000, 1000, 1000, 1000, 1)
    ap.disarm()
    assert tuple(ap.output(LEVEL, 0.005, 2)) == (0.0, 0.0, 0.0, 0.0)


def test_failsafe_neutral_and_disarm_once_per_loss() -> None:
    ap = armed({"FS_PILOT_TIMEOUT": 1.0})
    ap.pop_texts()
    ap.manual_control(1000, 0, 500, 0, 0)
    assert ap.output(LEVEL, 0.005, S - 1).surge > 0  # just inside the timeout
    assert ap.armed and not ap.failsafe_pilot
    ap.output(LEVEL, 0.005, S)
    assert ap.failsafe_pilot and not ap.armed
    texts = [t for _, t in ap.pop_texts()]
    assert "Lost manual control" in texts
    ap.arm(LEVEL, S + 1)
    assert tuple(ap.output(LEVEL, 0.005, 2 * S)) == (0.0, 0.0, 0.0, 0.0)  # sticks neutral
    assert ap.armed  # acted once: re-arming during the same loss is allowed
    assert "Lost manual control" not in [t for _, t in ap.pop_texts()]
    ap.manual_control(0, 0, 500, 0, 3 * S)
    assert not ap.failsafe_pilot


def test_failsafe_warn_only_and_disabled() -> None:
    warn = armed({"FS_PILOT_INPUT": 1, "FS_PILOT_TIMEOUT": 0.5})
    warn.output(LEVEL, 0.005, S)
    assert warn.armed and warn.failsafe_pilot
    off = armed({"FS_PILOT_INPUT": 0, "FS_PILOT_TIMEOUT": 0.5})
    off.output(LEVEL, 0.005, 10 * S)
    assert off.armed and not off.failsafe_pilot


def test_modes_by_number_and_name() -> None:
    ap = ArduSub()
    for name, number in (("STABILIZE", 0), ("ALT_HOLD", 2), ("POSHOLD", 16), ("MANUAL", 19)):
        assert ap.set_mode(number, LEVEL) and ap.mode_name == name
    assert not ap.set_mode(7, LEVEL) and not ap.set_mode("ACRO", LEVEL)
    assert ap.mode == 19


def test_stabilize_turn_rate_and_heading_hold() -> None:
    ap = armed(mode="STABILIZE")
    ap.manual_control(0, 0, 500, 500, 0)
    # r = 500 at gain 0.5 -> 1600 us; 40 us dead zone: (100 - 40) / 360 * 4500 cd = 750 cd,
    # times ACRO_YAW_P 4.5 = 33.75 deg/s asked
    t = ap.output(LEVEL, 0.005, 1)
    assert t.yaw > 0
    at_rate = LEVEL._replace(yaw_rate=math.radians(33.75))
    assert ap.output(at_rate, 0.005, 2).yaw == pytest.approx(0.0, abs=1e-6)
    ap.manual_control(0, 0, 500, 0, 3)
    ap.output(LEVEL._replace(yaw=0.3), 0.005, 4)  # settle window: heading taken as it comes
    later = S
    pushed = ap.output(LEVEL._replace(yaw=0.5), 0.005, later)  # pushed right after settling
    assert pushed.yaw < 0  # turns back towards the held heading


def test_small_yaw_sticks_are_in_the_dead_zone_outside_manual() -> None:
    from lockctl.sim.ardusub import yaw_control_in

    ap = armed(mode="ALT_HOLD")
    ap.manual_control(0, 0, 500, 150, 0)  # 1530 us: inside ArduSub's 40 us dead zone
    assert ap.output(LEVEL, 0.005, 1).yaw == 0.0  # holds the heading, does not turn
    assert yaw_control_in(1.0) == 4500.0 and yaw_control_in(0.5) == 2000.0
    assert yaw_control_in(-0.1) == 0.0
    assert yaw_control_in(0.25) == pytest.approx(750.0) == -yaw_control_in(-0.25)
    manual = armed(mode="MANUAL")
    manual.manual_control(0, 0, 500, 150, 0)
    assert manual.output(LEVEL, 0.005, 1).yaw == pytest.approx(0.075)  # no dead zone


def test_alt_hold_holds_depth_and_manual_passes_through() -> None:
    ap = armed(mode="ALT_HOLD")
    deeper = ap.output(LEVEL._replace(depth=1.3), 0.005, 1).heave
    assert deeper > 0  # too deep: thrust up
    ap = armed(mode="ALT_HOLD")
    ap.manual_control(0, 0, 1000, 0, 1)
    assert ap.output(LEVEL, 0.005, 2).heave > 0  # climb asked
    man = armed()
    assert man.output(LEVEL._replace(depth=1.3), 0.005, 1).heave == 0.0


@pytest.mark.parametrize(
    ("action", "armed_after", "mode_after"),
    [(0, True, "MANUAL"), (1, True, "MANUAL"), (2, False, "MANUAL"), (3, True, "ALT_HOLD")],
)
def test_gcs_failsafe_once_a_gcs_was_seen(action: int, armed_after: bool, mode_after: str) -> None:
    ap = armed({"FS_GCS_ENABLE": action, "FS_GCS_TIMEOUT": 2.0, "FS_PILOT_INPUT": 0})
    ap.output(LEVEL, 0.005, 10 * S)
    assert ap.armed  # no GCS heartbeat ever: nothing to lose
    ap.gcs_heartbeat(10 * S, sysid=200)  # not our GCS
    ap.output(LEVEL, 0.005, 20 * S)
    assert ap.armed and not ap.failsafe_gcs
    ap.gcs_heartbeat(20 * S, sysid=255)
    ap.output(LEVEL, 0.005, 22 * S - 1)
    assert ap.armed and not ap.failsafe_gcs
    ap.pop_texts()
    ap.output(LEVEL, 0.005, 22 * S)
    assert ap.armed == armed_after and ap.mode_name == mode_after
    texts = [t for _, t in ap.pop_texts()]
    assert ("MYGCS: 255, heartbeat lost" in texts) == (action != 0)
    ap.gcs_heartbeat(23 * S, sysid=255)
    assert not ap.failsafe_gcs
