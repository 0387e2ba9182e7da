"""What the simulated ArduSub sends: its telemetry messages, their default rates, the
REQUEST_DATA_STREAM streams, each encoded from one :class:`Telemetry` snapshot.

:class:`lockctl.sim.mavlink_server.MavlinkServer` schedules them (rates from
SET_MESSAGE_INTERVAL, MAV_CMD_SET_MESSAGE_INTERVAL or REQUEST_DATA_STREAM) and calls
:func:`send_telemetry` for each one due.
"""

from __future__ import annotations

import math
import threading
from typing import Any, NamedTuple

from pymavlink.dialects.v20 import ardupilotmega as mav

from lockctl.sim.ardusub import MODES, ArduSub, VehicleState

DEFAULT_RATES_HZ: dict[int, float] = {
    mav.MAVLINK_MSG_ID_HEARTBEAT: 1.0,
    mav.MAVLINK_MSG_ID_ATTITUDE: 10.0,
    mav.MAVLINK_MSG_ID_VFR_HUD: 4.0,
    mav.MAVLINK_MSG_ID_GLOBAL_POSITION_INT: 4.0,
    mav.MAVLINK_MSG_ID_SCALED_PRESSURE2: 2.0,
    mav.MAVLINK_MSG_ID_SYS_STATUS: 2.0,
    mav.MAVLINK_MSG_ID_NAMED_VALUE_FLOAT: 1.0,
    mav.MAVLINK_MSG_ID_RC_CHANNELS: 4.0,  # the pilot's sticks as the vehicle applies them
}
#: what AUTOPILOT_VERSION reports: the ArduSub release whose behaviour is modelled
ARDUSUB_VERSION = (4, 1, 2)
_BASE_MODE = (
    mav.MAV_MODE_FLAG_STABILIZE_ENABLED
    | mav.MAV_MODE_FLAG_MANUAL_INPUT_ENABLED
    | mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
)
_SENSORS = (
    mav.MAV_SYS_STATUS_SENSOR_3D_GYRO
    | mav.MAV_SYS_STATUS_SENSOR_3D_ACCEL
    | mav.MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE
    | mav.MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS
    | mav.MAV_SYS_STATUS_AHRS
)
_CAPS = (
    mav.MAV_PROTOCOL_CAPABILITY_MAVLINK2
    | mav.MAV_PROTOCOL_CAPABILITY_PARAM_FLOAT
    | mav.MAV_PROTOCOL_CAPABILITY_COMMAND_INT
)
#: every message send_message() knows (periodic ones plus those sent on request)
SENDABLE = frozenset(DEFAULT_RATES_HZ) | {mav.MAVLINK_MSG_ID_AUTOPILOT_VERSION}
# REQUEST_DATA_STREAM stream ids -> the messages ArduPilot puts in them (that we have).
STREAMS: dict[int, tuple[int, ...]] = {
    mav.MAV_DATA_STREAM_RAW_SENSORS: (mav.MAVLINK_MSG_ID_SCALED_PRESSURE2,),
    mav.MAV_DATA_STREAM_EXTENDED_STATUS: (mav.MAVLINK_MSG_ID_SYS_STATUS,),
    mav.MAV_DATA_STREAM_POSITION: (mav.MAVLINK_MSG_ID_GLOBAL_POSITION_INT,),
    mav.MAV_DATA_STREAM_EXTRA1: (mav.MAVLINK_MSG_ID_ATTITUDE,),
    mav.MAV_DATA_STREAM_EXTRA2: (mav.MAVLINK_MSG_ID_VFR_HUD,),
    mav.MAV_DATA_STREAM_EXTRA3: (mav.MAVLINK_MSG_ID_NAMED_VALUE_FLOAT,),
    mav.MAV_DATA_STREAM_RC_CHANNELS: (mav.MAVLINK_MSG_ID_RC_CHANNELS,),
}


class Telemetry(NamedTuple):
    """A consistent snapshot of the simulated vehicle for one round of telemetry."""

    roll: float
    pitch: float
    yaw: float  # rad, NED
    rollspeed: float
    pitchspeed: float
    yawspeed: float
    state: VehicleState  # depth (+ down), climb rate (+ up), ...
    throttle: float = 0.0  # last heave demand, -1..1


def send_telemetry(
    enc: Any, msg_id: int, t: Telemetry, *, boot_ms: int, ap: ArduSub, lock: threading.Lock
) -> bool:
    """Send one message of the kinds we have with the encoder ``enc`` (pymavlink's
    ``MAVLink``), from the snapshot ``t`` and the autopilot's state (read under ``lock``);
    False for a kind we do not send."""
    depth, climb = t.state.depth, t.state.climb_rate
    if msg_id == mav.MAVLINK_MSG_ID_HEARTBEAT:
        with lock:
            armed, mode, fs = ap.armed, ap.mode, ap.failsafe_pilot
        base = _BASE_MODE
        if mode == MODES["POSHOLD"]:
            base |= mav.MAV_MODE_FLAG_GUIDED_ENABLED
        if armed:
            base |= mav.MAV_MODE_FLAG_SAFETY_ARMED
        status = mav.MAV_STATE_ACTIVE if armed else mav.MAV_STATE_STANDBY
        status = mav.MAV_STATE_CRITICAL if fs else status
        enc.heartbeat_send(
            mav.MAV_TYPE_SUBMARINE, mav.MAV_AUTOPILOT_ARDUPILOTMEGA, base, mode, status
        )
    elif msg_id == mav.MAVLINK_MSG_ID_ATTITUDE:
        enc.attitude_send(boot_ms, t.roll, t.pitch, t.yaw, t.rollspeed, t.pitchspeed, t.yawspeed)
    elif msg_id == mav.MAVLINK_MSG_ID_VFR_HUD:
        heading = int(round(math.degrees(t.yaw))) % 360
        throttle = int(round(abs(t.throttle) * 100))
        enc.vfr_hud_send(0.0, 0.0, heading, throttle, -depth, climb)
    elif msg_id == mav.MAVLINK_MSG_ID_GLOBAL_POSITION_INT:
        hdg = int(round(math.degrees(t.yaw) * 100)) % 36000
        alt_mm = int(round(-depth * 1000))
        enc.global_position_int_send(
            boot_ms, 0, 0, alt_mm, alt_mm, 0, 0, int(round(-climb * 100)), hdg
        )
    elif msg_id == mav.MAVLINK_MSG_ID_SCALED_PRESSURE2:
        # fresh water (ArduSub BARO_SPEC_GRAV 1.0): 997 kg/m3 * 9.81 m/s2 per metre
        press = 1013.25 + max(depth, 0.0) * 997.0 * 9.80665 / 100.0
        enc.scaled_pressure2_send(boot_ms, press, 0.0, 2200)
    elif msg_id == mav.MAVLINK_MSG_ID_SYS_STATUS:
        # all present, enabled and healthy; a 4S battery at 16.0 V, 2.5 A, 90 %
        ss = _SENSORS
        enc.sys_status_send(ss, ss, ss, 150, 16000, 250, 90, 0, 0, 0, 0, 0, 0)
    elif msg_id == mav.MAVLINK_MSG_ID_NAMED_VALUE_FLOAT:
        enc.named_value_float_send(boot_ms, b"PilotGain", float(ap.gain))
    elif msg_id == mav.MAVLINK_MSG_ID_RC_CHANNELS:
        with lock:
            ch = ap.rc_channels()
        unused = [65535] * 10  # channels 9-18: not present
        enc.rc_channels_send(boot_ms, 8, *ch, *unused, 255)
    elif msg_id == mav.MAVLINK_MSG_ID_AUTOPILOT_VERSION:
        # flight_sw_version: major, minor, patch, FIRMWARE_VERSION_TYPE_OFFICIAL (255)
        major, minor, patch = ARDUSUB_VERSION
        version = major << 24 | minor << 16 | patch << 8 | 255
        zeros = [0] * 8
        enc.autopilot_version_send(_CAPS, version, 0, 0, 0, zeros, zeros, zeros, 0, 0, 0)
    else:
        return False
    return True
