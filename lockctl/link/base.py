"""What a vehicle link needs besides its threads: the MAVLink dialect, ArduSub's mode
numbers, URL parsing, the signing key and the status it reports (``lockctl.link.vehicle``
re-exports them)."""

from __future__ import annotations

import os
import re
from dataclasses import dataclass, field
from typing import Any

# ArduPilot's MAVLink 2 dialect (signing, MANUAL_CONTROL extensions), for messages and
# constants: imported as a module, it needs no environment variable (unlike mavutil).
from pymavlink.dialects.v20 import ardupilotmega as mav

from lockctl.errors import LockctlError

__all__ = [
    "MODES",
    "MODE_NAMES",
    "LinkStatus",
    "mav",
    "mavlink2_connection",
    "mode_number",
    "parse_url",
    "result_name",
]

MODES: dict[str, int] = {
    "STABILIZE": 0,
    "ACRO": 1,
    "ALT_HOLD": 2,
    "AUTO": 3,
    "GUIDED": 4,
    "CIRCLE": 7,
    "SURFACE": 9,
    "POSHOLD": 16,
    "MANUAL": 19,
    "MOTOR_DETECT": 20,
    "SURFTRAK": 21,
}
MODE_NAMES = {v: k for k, v in MODES.items()}
_URL_HELP = "expected udpin:HOST:PORT, udpout:HOST:PORT, tcp:HOST:PORT or serial:DEVICE[:BAUD]"
_HOSTPORT = re.compile(r"^(udpin|udpout|udp|udpbcast|tcp|tcpin):([A-Za-z0-9_.\-]+):(\d{1,5})$")


@dataclass(frozen=True)
class LinkStatus:
    url: str
    connected: bool  # a vehicle heartbeat was seen at least once
    link_ok: bool  # ... and the last one is younger than the loss threshold
    heartbeat_age_s: float
    heartbeat_hz: float
    armed: bool
    mode: str
    mode_number: int
    vehicle_type: int
    autopilot: int
    sysid: int
    yaw: float
    roll: float
    pitch: float
    depth: float
    attitude_stamp_ns: int
    other_gcs: bool  # another ground station sends MANUAL_CONTROL
    params: dict[str, float] = field(default_factory=dict)
    # RC_CHANNELS checked while rovlock sent neutral, those not centred, the first of them
    # (lockctl.link.sticks: another pilot on another port of the autopilot)
    sticks: tuple[int, int, str] = (0, 0, "")


def parse_url(url: str) -> tuple[str, int]:
    """Validate a vehicle URL; return (pymavlink device string, baud)."""
    m = _HOSTPORT.match(url.strip())
    if m:
        kind, host, port = m.group(1), m.group(2), int(m.group(3))
        if not 0 < port < 65536:
            msg = f"vehicle URL {url!r}: port {port} out of range"
            raise LockctlError(msg)
        return f"{'udpin' if kind == 'udp' else kind}:{host}:{port}", 115200
    dev = url[7:] if url.startswith("serial:") else url
    if dev.startswith("/dev/") or re.match(r"^COM\d+", dev):
        path, _, baud = dev.partition(":")
        if baud and not baud.isdigit():
            msg = f"vehicle URL {url!r}: baud {baud!r} is not a number"
            raise LockctlError(msg)
        return path, int(baud or 115200)
    msg = f"malformed vehicle URL {url!r}: {_URL_HELP}"
    raise LockctlError(msg)


def mode_number(mode: str | int) -> int:
    """An ArduSub mode by name (any case) or number; LockctlError for anything else, so a
    bad name is refused before connecting."""
    if isinstance(mode, int) or mode.isdigit():
        return int(mode)
    if mode.upper() not in MODES:
        msg = f"unknown mode {mode!r}: one of {', '.join(MODES)} or a number"
        raise LockctlError(msg)
    return MODES[mode.upper()]


def result_name(res: int) -> str:
    """A MAV_RESULT by name (ACCEPTED, DENIED, ...), or its number when unknown."""
    entry = mav.enums.get("MAV_RESULT", {}).get(res)
    return entry.name if entry is not None else str(res)


def mavlink2_connection(device: str, **options: Any) -> Any:
    """``pymavlink.mavutil.mavlink_connection(device, **options)`` speaking MAVLink 2 with
    ArduPilot's dialect.

    pymavlink has no per-connection protocol: every connection packs and parses with the
    module global ``mavutil.mavlink``, which ``set_dialect`` picks from the ``MAVLINK20``
    environment variable (at mavutil's import, and again whenever a MAVLink 1 connection
    sees a MAVLink 2 frame, when pymavlink sets the variable itself).  So the variable has
    to be set for the process; it is set here, when a link is created, not when
    ``lockctl.link.vehicle`` is imported: a program that only parses URLs or mode names keeps its
    environment.  An existing value is kept (pymavlink only asks whether it is set).
    """
    os.environ.setdefault("MAVLINK20", "1")
    from pymavlink import mavutil

    if mavutil.mavlink is not mav:  # mavutil came in earlier without it (or another dialect)
        mavutil.set_dialect("ardupilotmega")
    return mavutil.mavlink_connection(device, **options)
