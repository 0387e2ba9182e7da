"""The vehicle link: ArduSub over pymavlink, as a BlueROV2 topside GCS.

One connection, two threads:

- the reader parses every frame from the vehicle, keeps heartbeat, mode,
  armed, attitude and depth, collects COMMAND_ACK and PARAM_VALUE answers and
  hands each raw frame to ``on_record`` (the recorder's ``/vehicle/mavlink``);
- the sender emits the GCS HEARTBEAT at 1 Hz (sysid 255, MAV_TYPE_GCS: ArduSub
  ignores MANUAL_CONTROL from any other sysid than its GCS) and repeats the
  current MANUAL_CONTROL at ``manual_hz``, far inside FS_PILOT_TIMEOUT.

Safety: the current command falls back to neutral by itself when the caller
has not refreshed it for ``command_ttl_ns`` (a stuck control loop therefore
cannot leave thrust on) and :meth:`close` sends neutral before anything else.
"""

from __future__ import annotations

import hashlib
import os
import re
import threading
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from lockctl.errors import LockctlError
from recorder.records import ImuRecord, MavlinkRecord

# MAVLink 2 (signing, MANUAL_CONTROL extensions); must be set before the dialect loads.
os.environ.setdefault("MAVLINK20", "1")
from pymavlink import mavutil  # noqa: E402

if getattr(mavutil.mavlink, "WIRE_PROTOCOL_VERSION", "1.0") != "2.0":
    mavutil.set_dialect("ardupilotmega")
mav = mavutil.mavlink

NEUTRAL: tuple[int, int, int, int] = (0, 0, 500, 0)
MODES: dict[str, int] = {
    "STABILIZE": 0, "ACRO": 1, "ALT_HOLD": 2, "AUTO": 3, "GUIDED": 4, "CIRCLE": 7,
    "SURFACE": 9, "POSHOLD": 16, "MANUAL": 19, "MOTOR_DETECT": 20, "SURFTRAK": 21,
}  # fmt: skip
MODE_NAMES = {v: k for k, v in MODES.items()}
#: read back for the session record (ArduSub names; unknown ones simply stay absent)
PARAM_NAMES = (
    "FS_PILOT_TIMEOUT", "FS_PILOT_INPUT", "FS_GCS_ENABLE", "FS_GCS_TIMEOUT", "FS_LEAK_ENABLE",
    "FS_PRESS_ENABLE", "FS_TEMP_ENABLE", "FS_EKF_ACTION", "FS_BATT_ENABLE", "FS_TERRAIN_ENAB",
    "FS_CRASH_CHECK", "JS_GAIN_DEFAULT", "JS_GAIN_MAX", "JS_GAIN_MIN", "JS_GAIN_STEPS",
)  # fmt: skip
_URL_HELP = "expected udpin:HOST:PORT, udpout:HOST:PORT, tcp:HOST:PORT or serial:DEVICE[:BAUD]"
_HOSTPORT = re.compile(r"^(udpin|udpout|udp|udpbcast|tcp|tcpin):([A-Za-z0-9_.\-]+):(\d{1,5})$")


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


def load_signing_key(path: Path) -> bytes:
    """32 raw bytes, 64 hex digits, or a passphrase (SHA-256, as QGC/Mission Planner do)."""
    try:
        raw = Path(path).read_bytes()
    except OSError as exc:
        msg = f"signing key {path}: {exc.strerror or exc}"
        raise LockctlError(msg) from None
    if len(raw) == 32:
        return raw
    text = raw.decode("utf-8", "replace").strip()
    if re.fullmatch(r"[0-9a-fA-F]{64}", text):
        return bytes.fromhex(text)
    if not text:
        msg = f"signing key {path} is empty"
        raise LockctlError(msg)
    return hashlib.sha256(text.encode()).digest()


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


class VehicleLink:
    """A GCS link to one ArduSub vehicle (see the module docstring)."""

    def __init__(
        self,
        url: str,
        *,
        sysid: int = 255,
        compid: int = 190,  # MAV_COMP_ID_MISSIONPLANNER, what GCSs use
        signing_key: Path | None = None,
        attitude_hz: float = 50.0,
        manual_hz: float = 25.0,
        lost_after_ns: int = 2_000_000_000,
        command_ttl_ns: int = 500_000_000,
        clock: Callable[[], int] = time.time_ns,
        monotonic: Callable[[], int] = time.monotonic_ns,
        on_record: Callable[[MavlinkRecord], None] | None = None,
        on_attitude: Callable[[ImuRecord], None] | None = None,
        on_event: Callable[[str, dict[str, Any]], None] | None = None,
    ) -> None:
        self.url = url
        self._device, self._baud = parse_url(url)
        self._sysid, self._compid = sysid, compid
        self._key = load_signing_key(signing_key) if signing_key else None
        self._attitude_hz, self._manual_period = attitude_hz, int(1e9 / manual_hz)
        self._lost_after, self._ttl = lost_after_ns, command_ttl_ns
        self._clock, self._mono = clock, monotonic
        self._on_record, self._on_attitude, self._on_event = on_record, on_attitude, on_event
        self._conn: Any = None
        self._tx_lock = threading.Lock()  # pymavlink's packer (seq, signing) is not thread safe
        self._state = threading.Condition()
        self._stop = threading.Event()
        self._threads: list[threading.Thread] = []
        self._cmd: tuple[int, int, int, int] = NEUTRAL
        self._cmd_set_ns = 0
        self._last_manual_ns = 0
        self._target = (1, 1)
        self._hb_ns = 0
        self._hb_times: deque[int] = deque(maxlen=10)
        self._hb: Any = None
        self._att: ImuRecord | None = None
        self._depth = float("nan")
        self._acks: dict[int, int] = {}
        self._params: dict[str, float] = {}
        self._other_gcs_ns = 0
        self.pilot_gain: float | None = None  # ArduSub's live joystick gain (PilotGain)
        self.vehicle_signs = False  # its heartbeats come signed (MAVLink 2 signing)
        self._was_ok = self._ever_ok = False
        self.closed = False

    # -- lifecycle ------------------------------------------------------------------------
    def open(self, timeout_s: float = 5.0) -> None:
        """Connect, start the threads, wait for the vehicle's first heartbeat."""
        try:
            self._conn = mavutil.mavlink_connection(
                self._device, baud=self._baud, source_system=self._sysid,
                source_component=self._compid, retries=1, reconnect_delay=0.2,
            )  # fmt: skip
        except (OSError, ValueError) as exc:
            msg = f"cannot open vehicle link {self.url}: {getattr(exc, 'strerror', None) or exc}"
            raise LockctlError(msg) from None
        if self._key:
            self._conn.setup_signing(self._key, sign_outgoing=True)
        for name, fn in (("mav-rx", self._rx_loop), ("mav-tx", self._tx_loop)):
            t = threading.Thread(target=fn, name=name, daemon=True)
            t.start()
            self._threads.append(t)
        if not self.wait_heartbeat(timeout_s):
            self.close()
            hint = " (signing on: does the vehicle have the same key?)" if self._key else ""
            msg = f"no heartbeat from the vehicle at {self.url} within {timeout_s:g} s{hint}"
            raise LockctlError(msg)
        if self.vehicle_signs and self._key is None:
            self.close()
            msg = (f"the vehicle at {self.url} signs its MAVLink and ignores unsigned commands:"
                   " give its signing key")  # fmt: skip
            raise LockctlError(msg)
        self._request_streams()

    def wait_heartbeat(self, timeout_s: float) -> bool:
        deadline = self._mono() + int(timeout_s * 1e9)
        with self._state:
            while self._hb_ns == 0 and not self._stop.is_set():
                left = (deadline - self._mono()) / 1e9
                if left <= 0:
                    return False
                self._state.wait(min(left, 0.1))
        return self._hb_ns != 0

    def close(self) -> None:
        """Neutral first (three times: UDP may drop one), then stop the threads. Idempotent."""
        if self.closed:
            return
        self.closed = True
        if self._conn is not None:
            self._cmd = NEUTRAL
            for _ in range(3):
                self._transmit(NEUTRAL)
        self._stop.set()
        for t in self._threads:
            t.join(timeout=1.0)
        if self._conn is not None:
            try:
                self._conn.close()
            except OSError:
                pass

    # -- commands ---------------------------------------------------------------------------
    def send_manual(self, x: int, y: int, z: int, r: int) -> int:
        """Send MANUAL_CONTROL now and make it the repeated command; monotonic ns sent."""
        cmd = (int(x), int(y), int(z), int(r))
        self._cmd, self._cmd_set_ns = cmd, self._mono()
        return self._transmit(cmd)

    def _transmit(self, cmd: tuple[int, int, int, int]) -> int:
        if self._conn is None or self._stop.is_set():
            return self._mono()
        self._send(self._conn.mav.manual_control_encode(self._target[0], *cmd, 0))
        self._last_manual_ns = self._mono()
        return self._last_manual_ns

    def neutral(self) -> int:
        return self.send_manual(*NEUTRAL)

    def arm(self, *, force: bool = False, timeout_s: float = 3.0) -> None:
        self._arm_disarm(1, force, timeout_s)

    def disarm(self, *, force: bool = False, timeout_s: float = 3.0) -> None:
        self.neutral()  # never disarm with thrust requested
        self._arm_disarm(0, force, timeout_s)

    def _arm_disarm(self, arm: int, force: bool, timeout_s: float) -> None:
        what = "arm" if arm else "disarm"
        res = self.command_long(
            mav.MAV_CMD_COMPONENT_ARM_DISARM, arm, 21196 if force else 0, timeout_s=timeout_s
        )
        if res is None:
            msg = f"{what}: no COMMAND_ACK from the vehicle within {timeout_s:g} s{self._hint()}"
            raise LockctlError(msg)
        if res != mav.MAV_RESULT_ACCEPTED:
            msg = f"{what}: the vehicle refused ({_result_name(res)})"
            raise LockctlError(msg)

    def _hint(self) -> str:
        if self.vehicle_signs and self._key is None:
            return " (the vehicle signs its messages and ignores unsigned ones: give its key)"
        return ""

    def set_mode(self, mode: str | int, timeout_s: float = 3.0) -> None:
        """By ArduSub name or number; confirmed by COMMAND_ACK or by the heartbeat."""
        num = mode_number(mode)
        flag = mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
        res = self.command_long(mav.MAV_CMD_DO_SET_MODE, flag, num, timeout_s=timeout_s)
        if res is not None and res != mav.MAV_RESULT_ACCEPTED:
            msg = f"mode {MODE_NAMES.get(num, num)}: the vehicle refused ({_result_name(res)})"
            raise LockctlError(msg)
        deadline = self._mono() + int(timeout_s * 1e9)
        while self._mono() < deadline:
            if self._hb is not None and self._hb.custom_mode == num:
                return
            time.sleep(0.02)
        msg = (f"mode {MODE_NAMES.get(num, num)}: not in the heartbeat within {timeout_s:g} s"
               f"{self._hint()}")  # fmt: skip
        raise LockctlError(msg)

    def command_long(self, command: int, *params: float, timeout_s: float = 3.0) -> int | None:
        """Send COMMAND_LONG; return the MAV_RESULT of its COMMAND_ACK or None on timeout."""
        p = [float(v) for v in params] + [0.0] * (7 - len(params))
        with self._state:
            self._acks.pop(command, None)
        msg = self._conn.mav.command_long_encode(*self._target, command, 0, *p)
        self._send(msg)
        deadline = self._mono() + int(timeout_s * 1e9)
        with self._state:
            while command not in self._acks:
                left = (deadline - self._mono()) / 1e9
                if left <= 0 or self._stop.is_set():
                    return None
                self._state.wait(min(left, 0.1))
            return self._acks.pop(command)

    def read_params(
        self, names: tuple[str, ...] = PARAM_NAMES, timeout_s: float = 2.0, settle_s: float = 0.3
    ) -> dict:
        """PARAM_REQUEST_READ each name; return what answered within the timeout."""
        for name in names:
            if name not in self._params:
                msg = self._conn.mav.param_request_read_encode(*self._target, name.encode(), -1)
                self._send(msg)
        # a vehicle answers within a few ms and stays silent on names it does not have:
        # stop once no new answer came for `settle_s` after the first one
        deadline = self._mono() + int(timeout_s * 1e9)
        seen, quiet_since = -1, self._mono()
        while self._mono() < deadline and not all(n in self._params for n in names):
            n = sum(name in self._params for name in names)
            if n != seen:
                seen, quiet_since = n, self._mono()
            elif n > 0 and self._mono() - quiet_since > settle_s * 1e9:
                break
            time.sleep(0.01)
        with self._state:
            return {n: self._params[n] for n in names if n in self._params}

    def _request_streams(self) -> None:
        """SET_MESSAGE_INTERVAL for ATTITUDE and VFR_HUD; older firmware: REQUEST_DATA_STREAM."""
        res = self.command_long(
            mav.MAV_CMD_SET_MESSAGE_INTERVAL, mav.MAVLINK_MSG_ID_ATTITUDE,
            1e6 / self._attitude_hz, timeout_s=1.0,
        )  # fmt: skip
        if res == mav.MAV_RESULT_ACCEPTED:
            self.command_long(
                mav.MAV_CMD_SET_MESSAGE_INTERVAL, mav.MAVLINK_MSG_ID_VFR_HUD, 2e5, timeout_s=0.5
            )
            return
        for stream, hz in ((mav.MAV_DATA_STREAM_EXTRA1, self._attitude_hz),
                           (mav.MAV_DATA_STREAM_EXTRA2, 5)):  # fmt: skip
            msg = self._conn.mav.request_data_stream_encode(*self._target, stream, int(hz), 1)
            self._send(msg)

    # -- observation ----------------------------------------------------------------------------
    def attitude(self) -> ImuRecord | None:
        return self._att

    def other_gcs(self) -> bool:
        """Another ground station sent MANUAL_CONTROL within the last 5 s."""
        return self._other_gcs_ns != 0 and self._mono() - self._other_gcs_ns < 5_000_000_000

    def link_ok(self) -> bool:
        return self._hb_ns != 0 and self._mono() - self._hb_ns < self._lost_after

    def status(self) -> LinkStatus:
        hb, att, now = self._hb, self._att, self._mono()
        times = list(self._hb_times)
        rate = (len(times) - 1) / ((times[-1] - times[0]) / 1e9) if len(times) > 2 else 0.0
        num = int(hb.custom_mode) if hb is not None else -1
        with self._state:
            params = dict(self._params)
        return LinkStatus(
            url=self.url, connected=self._hb_ns != 0, link_ok=self.link_ok(),
            heartbeat_age_s=(now - self._hb_ns) / 1e9 if self._hb_ns else float("inf"),
            heartbeat_hz=rate,
            armed=bool(hb and hb.base_mode & mav.MAV_MODE_FLAG_SAFETY_ARMED),
            mode=MODE_NAMES.get(num, str(num)) if hb is not None else "?", mode_number=num,
            vehicle_type=int(hb.type) if hb is not None else -1,
            autopilot=int(hb.autopilot) if hb is not None else -1, sysid=self._target[0],
            yaw=att.yaw if att else float("nan"), roll=att.roll if att else float("nan"),
            pitch=att.pitch if att else float("nan"), depth=self._depth,
            attitude_stamp_ns=att.stamp_ns if att else 0,
            other_gcs=self.other_gcs(),
            params=params,
        )  # fmt: skip

    # -- threads ---------------------------------------------------------------------------
    def _send(self, msg: Any) -> None:
        try:
            with self._tx_lock:
                self._conn.mav.send(msg)
        except (OSError, RuntimeError):
            return  # a dead socket is seen as link loss through the heartbeat, not raised here
        if self._on_record is not None:
            self._on_record(MavlinkRecord(self._clock(), True, msg.get_type(), msg.get_msgbuf()))

    def _tx_loop(self) -> None:
        next_hb = 0
        while not self._stop.wait(0.005):
            now = self._mono()
            if now >= next_hb:
                next_hb = now + 1_000_000_000
                self._send(self._conn.mav.heartbeat_encode(
                    mav.MAV_TYPE_GCS, mav.MAV_AUTOPILOT_INVALID, 0, 0, mav.MAV_STATE_ACTIVE))
            if now - self._last_manual_ns >= self._manual_period:
                # repeat without refreshing the TTL: only the caller can keep thrust alive
                self._transmit(NEUTRAL if now - self._cmd_set_ns > self._ttl else self._cmd)

    def _rx_loop(self) -> None:
        while not self._stop.is_set():
            try:
                msg = self._conn.recv_match(blocking=True, timeout=0.1)
            except (OSError, ValueError):
                time.sleep(0.05)
                continue
            if msg is None:
                self._check_lost()
                continue
            kind = msg.get_type()
            if kind == "BAD_DATA":
                continue
            stamp = self._clock()
            if self._on_record is not None:
                self._on_record(MavlinkRecord(stamp, False, kind, bytes(msg.get_msgbuf())))
            self._handle(kind, msg, stamp)
            self._check_lost()

    def _handle(self, kind: str, msg: Any, stamp: int) -> None:
        src = (msg.get_srcSystem(), msg.get_srcComponent())
        if kind == "HEARTBEAT":
            if msg.type == mav.MAV_TYPE_GCS or msg.autopilot == mav.MAV_AUTOPILOT_INVALID:
                return  # another GCS, a camera manager, ...: not the vehicle
            now = self._mono()
            buf = msg.get_msgbuf()  # MAVLink 2 with the "signed" incompat flag
            self.vehicle_signs = len(buf) > 2 and buf[0] == 0xFD and bool(buf[2] & 0x01)
            with self._state:
                self._target, self._hb, self._hb_ns = src, msg, now
                self._hb_times.append(now)
                self._state.notify_all()
            if not self._was_ok:
                self._event("link_restored" if self._ever_ok else "link_up",
                            {"sysid": src[0], "compid": src[1]})  # fmt: skip
                self._was_ok = self._ever_ok = True
        elif kind == "ATTITUDE":
            att = ImuRecord(stamp, msg.roll, msg.pitch, msg.yaw, msg.rollspeed,
                            msg.pitchspeed, msg.yawspeed, int(msg.time_boot_ms))  # fmt: skip
            self._att = att
            if self._on_attitude is not None:
                self._on_attitude(att)
        elif kind == "VFR_HUD":
            self._depth = -float(msg.alt)  # ArduSub reports depth as negative altitude
        elif kind == "COMMAND_ACK":
            with self._state:
                self._acks[int(msg.command)] = int(msg.result)
                self._state.notify_all()
        elif kind == "PARAM_VALUE":
            name = msg.param_id if isinstance(msg.param_id, str) else msg.param_id.decode()
            with self._state:
                self._params[name.rstrip("\x00")] = float(msg.param_value)
        elif kind == "NAMED_VALUE_FLOAT":
            name = msg.name if isinstance(msg.name, str) else msg.name.decode()
            if name.rstrip("\x00") == "PilotGain":
                self.pilot_gain = float(msg.value)
        elif kind == "MANUAL_CONTROL":
            # we never receive our own frames, so this is another pilot on the same vehicle
            now = self._mono()
            if now - self._other_gcs_ns > 5_000_000_000:
                self._event("info", {"warning": "another ground station sends MANUAL_CONTROL",
                                     "sysid": src[0], "compid": src[1]})  # fmt: skip
            self._other_gcs_ns = now

    def _check_lost(self) -> None:
        if self._was_ok and not self.link_ok():
            self._was_ok = False
            self._event("link_lost", {"heartbeat_age_s": (self._mono() - self._hb_ns) / 1e9})

    def _event(self, kind: str, detail: dict[str, Any]) -> None:
        if self._on_event is not None:
            self._on_event(kind, detail)


def _result_name(res: int) -> str:
    entry = mav.enums.get("MAV_RESULT", {}).get(res)
    return entry.name if entry is not None else str(res)
