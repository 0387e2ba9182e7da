"""ArduSub as it behaves on a BlueROV2, as pure logic: no sockets, no clock of its own.

What is modelled, and where it comes from (ArduPilot's ArduSub sources):
- MANUAL_CONTROL -> RC override (``joystick.cpp``): x forward, y lateral right, r yaw right in
  -1000..1000, z throttle 0..1000 with 500 neutral (>500 up).  The pilot gain scales the sticks:
  ``rpyScale = 0.4 * gain`` and ``throttleScale = 0.8 * gain * JS_THR_GAIN`` around PWM 1500,
  clamped to 1100..1900, so at the default gain 0.5 a full stick gives half thrust.  The gain
  is latched from JS_GAIN_DEFAULT (clamped to JS_GAIN_MIN..JS_GAIN_MAX) at boot; here a
  PARAM_SET of JS_GAIN_DEFAULT re-latches it at once (a simulator convenience: the real vehicle
  needs a reboot or a gain button).  ArduSub has no parameter named JS_GAIN; the live gain is
  sent as NAMED_VALUE_FLOAT "PilotGain".
- MANUAL_CONTROL is taken only from MAV_GCS_SYSID and only when its target is SYSID_THISMAV;
  anything else is silently ignored (``GCS_MAVLINK_Sub``).
- Pilot-input failsafe (``failsafe.cpp``): no MANUAL_CONTROL for FS_PILOT_TIMEOUT seconds ->
  STATUSTEXT "Lost manual control", sticks to neutral, and with FS_PILOT_INPUT = 2 a disarm.
  It acts once per loss and clears when input resumes, as ArduSub does (so it also fires once
  after boot when no pilot is connected, while disarmed).  ArduSub's SITL compiles it out; this
  simulator keeps it because the controller must be tested against it.
- GCS failsafe (``failsafe_gcs_check``): once a heartbeat from MAV_GCS_SYSID has been seen, none
  for FS_GCS_TIMEOUT seconds while armed -> STATUSTEXT "MYGCS: 255, heartbeat lost" and the
  FS_GCS_ENABLE action: 1 warn, 2 disarm (ArduSub's default), 3 ALT_HOLD; 4 (surface mode)
  is not simulated and disarms.
- The other failsafe parameters a ground station reads (leak, pressure, temperature, EKF,
  battery, terrain, crash) exist with ArduSub's defaults; the simulator has no such sensors.
- Modes by number: STABILIZE 0, ALT_HOLD 2, POSHOLD 16, MANUAL 19.  MANUAL passes the sticks
  to the thrusters.  STABILIZE turns at ``control_in * ACRO_YAW_P`` centidegrees/s, where
  control_in is the yaw stick past ArduSub's 40 us dead zone (RC4_DZ) scaled to +-4500 cd
  (so a small yaw command does not turn the vehicle), and holds the heading 250 ms after
  the yaw stick is centred (``mode_stabilize.cpp``); roll and pitch are held level by the
  physics.  ALT_HOLD adds depth hold: the throttle outside THR_DZ asks for a climb rate up
  to PILOT_SPEED_UP / PILOT_SPEED_DN, inside it the depth is held.  POSHOLD (which ArduSub
  only allows with a position estimate, e.g. a DVL) is ALT_HOLD plus zero horizontal
  velocity while the sticks are centred.
- Disarmed: zero thrust.

The inner loops (heading and depth controllers) are rovlock's own simple P/PI loops on the
normalised thrust, not ArduPilot's attitude controller; their gains are in ``HoldGains``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import NamedTuple

from lockctl.errors import LockctlError
from lockctl.sim.physics import Thrust

MODES: dict[str, int] = {"STABILIZE": 0, "ALT_HOLD": 2, "POSHOLD": 16, "MANUAL": 19}
MODE_NAMES: dict[int, str] = {v: k for k, v in MODES.items()}

# MAV_PARAM_TYPE values (common.xml), so PARAM_VALUE tells the type like ArduPilot does.
PARAM_INT8, PARAM_INT16, PARAM_REAL32 = 2, 4, 9
PARAM_INT32 = 6

#: name -> (default, MAV_PARAM_TYPE, minimum, maximum); ArduSub's defaults.
PARAM_SPEC: dict[str, tuple[float, int, float, float]] = {
    "SYSID_THISMAV": (1, PARAM_INT16, 1, 255),
    # the GCS's sysid by this firmware's name (ArduSub SITL 90700977c5: MAV_GCS_SYSID; older
    # firmware called it SYSID_MYGCS, and had FS_BATT_ENABLE, which this one has not)
    "MAV_GCS_SYSID": (255, PARAM_INT16, 1, 255),
    "FS_PILOT_INPUT": (2, PARAM_INT8, 0, 2),  # 0 disabled, 1 warn only, 2 disarm
    "FS_PILOT_TIMEOUT": (3.0, PARAM_REAL32, 0.1, 3.0),
    "JS_GAIN_DEFAULT": (0.5, PARAM_REAL32, 0.1, 1.0),
    "JS_GAIN_MAX": (1.0, PARAM_REAL32, 0.2, 1.0),
    "JS_GAIN_MIN": (0.25, PARAM_REAL32, 0.1, 0.8),
    "JS_GAIN_STEPS": (4, PARAM_INT8, 1, 10),
    "JS_THR_GAIN": (1.0, PARAM_REAL32, 0.5, 4.0),
    "THR_DZ": (100, PARAM_INT16, 0, 400),  # throttle dead band, 0..1000 stick units
    "PILOT_SPEED_UP": (50.0, PARAM_INT16, 20, 500),  # cm/s
    "PILOT_SPEED_DN": (0.0, PARAM_INT16, 0, 500),  # cm/s, 0 = same as PILOT_SPEED_UP
    "ACRO_YAW_P": (4.5, PARAM_REAL32, 1.0, 10.0),
    "FS_GCS_ENABLE": (2, PARAM_INT8, 0, 4),  # 0 off, 1 warn, 2 disarm, 3 depth hold, 4 surface
    "FS_GCS_TIMEOUT": (5.0, PARAM_REAL32, 0.1, 120.0),  # s
    # values only (no such sensors in the simulator), ArduSub's defaults
    "FS_LEAK_ENABLE": (1, PARAM_INT8, 0, 2),
    "FS_PRESS_ENABLE": (0, PARAM_INT8, 0, 1),
    "FS_TEMP_ENABLE": (0, PARAM_INT8, 0, 1),
    "FS_EKF_ACTION": (0, PARAM_INT8, 0, 2),
    "FS_TERRAIN_ENAB": (0, PARAM_INT8, 0, 2),
    "FS_CRASH_CHECK": (0, PARAM_INT8, 0, 2),
    # the simulated 4S battery (SYS_STATUS) is measured like a BlueROV2's power sense module
    # (BATT_MONITOR 4, analog voltage and current); it never drains, so its failsafe
    # (AP_BattMonitor's defaults for Sub: no action, no thresholds) is a value only
    "BATT_MONITOR": (4, PARAM_INT8, 0, 30),
    "BATT_FS_LOW_ACT": (0, PARAM_INT8, 0, 3),  # 0 none, 2 disarm, 3 surface
    "BATT_FS_CRT_ACT": (0, PARAM_INT8, 0, 3),
    "BATT_LOW_VOLT": (0.0, PARAM_REAL32, 0.0, 100.0),  # V, 0 = no voltage threshold
    "BATT_LOW_MAH": (0, PARAM_INT32, 0, 100000),  # mAh left, 0 = no capacity threshold
}

SEVERITY_CRITICAL, SEVERITY_WARNING, SEVERITY_INFO = 2, 4, 6
_HEADING_SETTLE_NS = 250_000_000  # ArduSub waits 250 ms after the yaw stick centres


class VehicleState(NamedTuple):
    """What the autopilot senses; yaw in NED (+ = turning right), depth + down."""

    yaw: float
    yaw_rate: float
    depth: float
    climb_rate: float  # m/s, + = up
    surge_vel: float = 0.0  # m/s body frame, for POSHOLD only
    sway_vel: float = 0.0


@dataclass(frozen=True)
class HoldGains:
    """rovlock's heading and depth loops, on normalised thrust (documented, not ArduPilot's)."""

    yaw_angle_p: float = 2.0  # rad/s of rate demand per rad of heading error
    yaw_rate_max: float = math.radians(90.0)
    yaw_rate_p: float = 1.5  # thrust per rad/s of rate error
    depth_p: float = 1.0  # m/s of climb demand per m of depth error
    climb_p: float = 2.5  # thrust per m/s of climb-rate error
    climb_i: float = 1.0  # thrust per m/s*s, absorbs buoyancy
    climb_i_max: float = 0.5
    vel_p: float = 1.5  # POSHOLD: thrust per m/s


def _clamp(v: float, lo: float, hi: float) -> float:
    return lo if v < lo else hi if v > hi else v


def _wrap(a: float) -> float:
    return (a + math.pi) % (2.0 * math.pi) - math.pi


YAW_DEAD_ZONE_US = 40  # ArduSub's radio.cpp: channel_yaw->set_default_dead_zone(40)


def yaw_control_in(yaw: float) -> float:
    """ArduSub's channel_yaw->get_control_in() in centidegrees (-4500..4500) for the yaw
    channel at ``1500 + 400 yaw`` us: the RC angle input with its dead zone around the
    1500 us trim (RC4_DZ 40), scaled to the rest of the 1100..1900 range.  Used by the
    modes that turn at a pilot rate (STABILIZE, ALT_HOLD, POSHOLD); MANUAL takes the
    stick without a dead zone (norm_input)."""
    pwm = 1500.0 + 400.0 * yaw
    dz = YAW_DEAD_ZONE_US
    if pwm > 1500.0 + dz:
        return (pwm - 1500.0 - dz) * 4500.0 / (400.0 - dz)
    if pwm < 1500.0 - dz:
        return (pwm - 1500.0 + dz) * 4500.0 / (400.0 - dz)
    return 0.0


class Sticks(NamedTuple):
    """Normalised RC inputs after the gain (-1..1; throttle is 0 at z = 500)."""

    forward: float
    lateral: float
    throttle: float
    yaw: float
    throttle_in: float  # ArduSub's throttle control_in, 0..1000 (500 = centre)


class ArduSub:
    """The autopilot: parameters, arming, modes, pilot input, failsafe, hold loops."""

    def __init__(
        self,
        params: Mapping[str, float] | None = None,
        *,
        gains: HoldGains | None = None,
        boot_ns: int = 0,
    ) -> None:
        self.params: dict[str, float] = {k: float(v[0]) for k, v in PARAM_SPEC.items()}
        for name, value in (params or {}).items():
            if not self.set_param(name, value):
                msg = f"unknown ArduSub parameter {name!r}"
                raise LockctlError(msg)
        self.gains = gains or HoldGains()
        self.armed = False
        self.mode = MODES["MANUAL"]  # ArduSub boots in MANUAL (init_joystick)
        self.gain = self._boot_gain()
        self._raw = (0, 0, 500, 0)
        self.last_pilot_ns = boot_ns  # ArduSub starts the failsafe timer at boot
        self.failsafe_pilot = False
        self.failsafe_pilot_ns: int | None = None  # when it last acted (the autopilot's clock)
        self._pending_mode: int | None = None
        self.last_gcs_ns: int | None = None  # no GCS heartbeat seen yet: no GCS failsafe
        self.failsafe_gcs = False
        self._texts: list[tuple[int, str]] = []
        self._heading: float | None = None
        self._last_yaw_input_ns = -(10**18)
        self._depth_target: float | None = None
        self._climb_i = 0.0
        self.now_ns = boot_ns

    # -- parameters -------------------------------------------------------------------------
    def set_param(self, name: str, value: float) -> bool:
        spec = PARAM_SPEC.get(name)
        if spec is None or not math.isfinite(value):
            return False
        _, ptype, lo, hi = spec
        value = _clamp(float(value), lo, hi)
        if ptype != PARAM_REAL32:
            value = float(round(value))
        self.params[name] = value
        if name.startswith("JS_GAIN"):
            self.gain = self._boot_gain()
        return True

    def _boot_gain(self) -> float:
        p = self.params
        return _clamp(_clamp(p["JS_GAIN_DEFAULT"], p["JS_GAIN_MIN"], p["JS_GAIN_MAX"]), 0.1, 1.0)

    @property
    def pilot_command(self) -> tuple[int, int, int, int]:
        """The MANUAL_CONTROL applied now (x, y, z, r): the last one taken from the GCS, held
        until the pilot-input failsafe sets it to neutral."""
        return self._raw

    @property
    def mode_name(self) -> str:
        return MODE_NAMES.get(self.mode, str(self.mode))

    # -- GCS input --------------------------------------------------------------------------
    def manual_control(
        self, x: int, y: int, z: int, r: int, now_ns: int, *, sysid: int = 255, target: int = 1
    ) -> bool:
        """Take a MANUAL_CONTROL; False (and nothing changes) when ArduSub would ignore it."""
        if sysid != int(self.params["MAV_GCS_SYSID"]) or target != int(
            self.params["SYSID_THISMAV"]
        ):
            return False
        self._raw = (int(x), int(y), int(z), int(r))
        self.last_pilot_ns = now_ns
        self.failsafe_pilot = False
        return True

    def gcs_heartbeat(self, now_ns: int, *, sysid: int) -> None:
        """A HEARTBEAT from a ground station; only MAV_GCS_SYSID feeds the GCS failsafe."""
        if sysid == int(self.params["MAV_GCS_SYSID"]):
            self.last_gcs_ns = now_ns
            self.failsafe_gcs = False

    def _channels(self) -> tuple[float, float, float, float]:
        """(throttle, yaw, forward, lateral) PWM: ArduSub's RC override of the sticks."""
        x, y, z, r = self._raw
        rpy = 0.4 * self.gain
        thr = 0.8 * self.gain * self.params["JS_THR_GAIN"]

        def pwm(v: float) -> float:
            return _clamp(round(v), 1100, 1900)

        ch_thr = pwm(z * thr + 1500 - 500 * thr)
        return ch_thr, pwm(r * rpy + 1500), pwm(x * rpy + 1500), pwm(y * rpy + 1500)

    def rc_channels(self) -> tuple[int, ...]:
        """RC_CHANNELS 1-8 as ArduSub reports them: the pilot's overrides (3 throttle,
        4 yaw, 5 forward, 6 lateral; 1 pitch, 2 roll, 7, 8 centred), whoever sent them."""
        thr, yaw, fwd, lat = (int(v) for v in self._channels())
        return (1500, 1500, thr, yaw, fwd, lat, 1500, 1500)

    def sticks(self) -> Sticks:
        ch_thr, ch_yaw, ch_fwd, ch_lat = self._channels()
        return Sticks(
            forward=(ch_fwd - 1500) / 400.0,
            lateral=(ch_lat - 1500) / 400.0,
            throttle=(ch_thr - 1500) / 400.0,
            yaw=(ch_yaw - 1500) / 400.0,
            throttle_in=(ch_thr - 1100) / 800.0 * 1000.0,
        )

    def arm(self, state: VehicleState, now_ns: int) -> bool:
        if not self.armed:
            self.armed = True
            self._reset_holds(state)
            self._texts.append((SEVERITY_INFO, "Arming motors"))
        return True

    def disarm(self, reason: str = "") -> bool:
        if self.armed:
            self.armed = False
            why = f": {reason}" if reason else ""
            self._texts.append((SEVERITY_INFO, f"Disarming motors{why}"))
        return True

    def set_mode(self, mode: int | str, state: VehicleState) -> bool:
        number = MODES.get(mode.upper()) if isinstance(mode, str) else int(mode)
        if number is None or number not in MODE_NAMES:
            return False
        if number != self.mode:
            self.mode = number
            self._reset_holds(state)
        return True

    def pop_texts(self) -> list[tuple[int, str]]:
        """STATUSTEXTs (severity, text) produced since the last call."""
        texts, self._texts = self._texts, []
        return texts

    # -- the 'main loop' --------------------------------------------------------------------
    def check_failsafe(self, now_ns: int) -> None:
        self.now_ns = now_ns
        self._check_gcs(now_ns)
        action = int(self.params["FS_PILOT_INPUT"])
        if action == 0:
            self.failsafe_pilot = False
            return
        timeout_ns = int(self.params["FS_PILOT_TIMEOUT"] * 1e9)
        if now_ns < self.last_pilot_ns + timeout_ns:
            self.failsafe_pilot = False
            return
        if self.failsafe_pilot:
            return  # act once per loss, as ArduSub
        self.failsafe_pilot = True
        self.failsafe_pilot_ns = now_ns
        self._texts.append((SEVERITY_CRITICAL, "Lost manual control"))
        self._raw = (0, 0, 500, 0)
        if action == 2:
            self.disarm("pilot input failsafe")

    def _check_gcs(self, now_ns: int) -> None:
        action = int(self.params["FS_GCS_ENABLE"])
        if action == 0 or self.last_gcs_ns is None or not self.armed:
            return
        if now_ns < self.last_gcs_ns + int(self.params["FS_GCS_TIMEOUT"] * 1e9):
            return
        if self.failsafe_gcs:
            return
        self.failsafe_gcs = True
        gcs = int(self.params["MAV_GCS_SYSID"])
        self._texts.append((SEVERITY_WARNING, f"MYGCS: {gcs}, heartbeat lost"))
        if action == 3:
            self._pending_mode = MODES["ALT_HOLD"]
        elif action in (2, 4):
            self.disarm("GCS failsafe")

    def output(self, state: VehicleState, dt_s: float, now_ns: int | None = None) -> Thrust:
        """One autopilot step: failsafe check, then the mode's thrust demand."""
        now = self.now_ns + int(dt_s * 1e9) if now_ns is None else now_ns
        self.check_failsafe(now)
        if self._pending_mode is not None:  # a failsafe asked for a mode: needs the state
            self.set_mode(self._pending_mode, state)
            self._pending_mode = None
        if not self.armed:
            self._reset_holds(state)
            return Thrust(0.0, 0.0, 0.0, 0.0)
        s = self.sticks()
        if self.mode == MODES["MANUAL"]:
            return Thrust(s.forward, s.lateral, s.throttle, s.yaw)
        yaw = self._yaw_hold(state, s, now)
        heave = s.throttle
        surge, sway = s.forward, s.lateral
        if self.mode in (MODES["ALT_HOLD"], MODES["POSHOLD"]):
            heave = self._depth_hold(state, s, dt_s)
        if self.mode == MODES["POSHOLD"]:
            g = self.gains
            if abs(s.forward) < 0.02:
                surge = _clamp(-g.vel_p * state.surge_vel, -1.0, 1.0)
            if abs(s.lateral) < 0.02:
                sway = _clamp(-g.vel_p * state.sway_vel, -1.0, 1.0)
        return Thrust(surge, sway, heave, yaw)

    def _reset_holds(self, state: VehicleState) -> None:
        self._heading = state.yaw
        self._depth_target = state.depth
        self._climb_i = 0.0

    def _yaw_hold(self, state: VehicleState, s: Sticks, now: int) -> float:
        g = self.gains
        yaw_in = yaw_control_in(s.yaw)
        if yaw_in != 0.0:
            # get_pilot_desired_yaw_rate: control_in (centidegrees) * ACRO_YAW_P -> cd/s
            rate_target = math.radians(yaw_in * self.params["ACRO_YAW_P"] / 100.0)
            self._heading = state.yaw
            self._last_yaw_input_ns = now
        elif now < self._last_yaw_input_ns + _HEADING_SETTLE_NS or self._heading is None:
            rate_target = 0.0  # let the turn stop before taking the heading to hold
            self._heading = state.yaw
        else:
            err = _wrap(self._heading - state.yaw)
            rate_target = _clamp(g.yaw_angle_p * err, -g.yaw_rate_max, g.yaw_rate_max)
        return _clamp(g.yaw_rate_p * (rate_target - state.yaw_rate), -1.0, 1.0)

    def _pilot_climb_rate(self, s: Sticks) -> float:
        """ArduSub's get_pilot_desired_climb_rate, in m/s."""
        dz = self.params["THR_DZ"]
        up = self.params["PILOT_SPEED_UP"]
        dn = self.params["PILOT_SPEED_DN"] or up
        top, bottom = 500.0 + dz, 500.0 - dz
        t = _clamp(s.throttle_in, 0.0, 1000.0)
        if t < bottom:
            return dn * (t - bottom) / bottom / 100.0
        if t > top:
            return up * (t - top) / (1000.0 - top) / 100.0
        return 0.0

    def _depth_hold(self, state: VehicleState, s: Sticks, dt_s: float) -> float:
        g = self.gains
        pilot = self._pilot_climb_rate(s)
        if pilot != 0.0 or self._depth_target is None:
            self._depth_target = state.depth
            climb_target = pilot
        else:
            climb_target = g.depth_p * (state.depth - self._depth_target)  # deeper -> climb
        err = climb_target - state.climb_rate
        self._climb_i = _clamp(
            self._climb_i + g.climb_i * err * dt_s, -g.climb_i_max, g.climb_i_max
        )
        return _clamp(g.climb_p * err + self._climb_i, -1.0, 1.0)
