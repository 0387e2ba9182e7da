"""The vehicle link: ArduSub over pymavlink, as a BlueROV2 topside GCS.

One connection, two threads:

- the reader parses every frame from the vehicle, hands each raw frame to ``on_record``
  (the recorder's ``/vehicle/mavlink``) and the parsed one to ``VehicleLink.rx``
  (:class:`lockctl.link.state.LinkState`), which keeps heartbeat, mode, armed, attitude and
  depth and collects COMMAND_ACK, PARAM_VALUE (``lockctl.link.params``) and TIMESYNC
  answers;
- the sender emits the GCS HEARTBEAT at 1 Hz (sysid 255, MAV_TYPE_GCS: ArduSub ignores
  MANUAL_CONTROL from any other sysid than its GCS) and repeats the current
  MANUAL_CONTROL at ``manual_hz``, far inside FS_PILOT_TIMEOUT.

Safety: the current command falls back to neutral by itself when the caller has not
refreshed it for ``command_ttl_ns`` (a stuck control loop therefore cannot leave thrust
on) and :meth:`close` sends neutral before anything else.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from lockctl.core.control import NEUTRAL
from lockctl.errors import LockctlError
from lockctl.link import base as link_base
from lockctl.link import params as link_params
from lockctl.link.base import MODE_NAMES, MODES, LinkStatus, mav, mode_number, parse_url
from lockctl.link.params import PARAM_NAMES
from lockctl.link.state import LinkState
from lockctl.signing import load_signing_key
from recorder.records import ImuRecord, MavlinkRecord

__all__ = [
    "MODES",
    "MODE_NAMES",
    "NEUTRAL",
    "PARAM_NAMES",
    "LinkStatus",
    "VehicleLink",
    "mav",
    "mode_number",
    "parse_url",
]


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
        self._ttl = command_ttl_ns
        self._clock, self._mono = clock, monotonic
        self._on_record = on_record
        #: what the vehicle has told us (heartbeat, attitude, answers), kept by the reader
        self.rx = LinkState(
            lost_after_ns=lost_after_ns,
            monotonic=monotonic,
            on_attitude=on_attitude,
            on_event=on_event,
        )
        self.param_cache = self.rx.param_cache  # PARAM_VALUE answers (lockctl.link.params)
        self._conn: Any = None
        self._tx_lock = threading.Lock()  # pymavlink's packer (seq, signing) is not thread safe
        self._stop = threading.Event()
        self._threads: list[threading.Thread] = []
        self._cmd: tuple[int, int, int, int] = NEUTRAL
        self._cmd_set_ns = 0
        self._last_manual_ns = 0
        self.closed = False

    # -- lifecycle ------------------------------------------------------------------------
    def open(self, timeout_s: float = 5.0) -> None:
        """Connect, start the threads, wait for the vehicle's first heartbeat."""
        try:
            self._conn = link_base.mavlink2_connection(
                self._device,
                baud=self._baud,
                source_system=self._sysid,
                source_component=self._compid,
                retries=1,
                reconnect_delay=0.2,
            )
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
            msg = (
                f"the vehicle at {self.url} signs its MAVLink: give its signing key (ArduSub"
                " refuses unsigned commands on its signed ports; its first serial port takes"
                " them, so this one may, but rovlock does not command a signed vehicle"
                " unsigned)"
            )
            raise LockctlError(msg)
        self._request_streams()

    def wait_heartbeat(self, timeout_s: float) -> bool:
        return self.rx.wait_heartbeat(timeout_s, self._stop)

    def close(self) -> None:
        """Neutral first (three times: UDP may drop one), then stop the threads, then neutral
        once more: a repeat that read the old command just before ``_cmd`` became neutral
        may have gone out after the burst, and the vehicle keeps the last one. Idempotent."""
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
            self._send_manual(NEUTRAL)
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
        return self._send_manual(cmd)

    def _send_manual(self, cmd: tuple[int, int, int, int]) -> int:
        self.send_msg(self._conn.mav.manual_control_encode(self.rx.target[0], *cmd, 0))
        self.rx.sticks.sent(cmd)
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
            msg = f"{what}: the vehicle refused ({link_base.result_name(res)})"
            raise LockctlError(msg)

    def _hint(self) -> str:
        if self.vehicle_signs and self._key is None:
            return " (the vehicle signs its messages and may refuse unsigned ones: give its key)"
        return ""

    def set_mode(self, mode: str | int, timeout_s: float = 3.0) -> None:
        """By ArduSub name or number; confirmed by COMMAND_ACK or by the heartbeat."""
        num = mode_number(mode)
        flag = mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
        res = self.command_long(mav.MAV_CMD_DO_SET_MODE, flag, num, timeout_s=timeout_s)
        if res is not None and res != mav.MAV_RESULT_ACCEPTED:
            why = link_base.result_name(res)
            msg = f"mode {MODE_NAMES.get(num, num)}: the vehicle refused ({why})"
            raise LockctlError(msg)
        deadline = self._mono() + int(timeout_s * 1e9)
        while self._mono() < deadline:
            if (hb := self.rx.hb) is not None and hb.custom_mode == num:
                return
            time.sleep(0.02)
        msg = (
            f"mode {MODE_NAMES.get(num, num)}: not in the heartbeat within {timeout_s:g} s"
            f"{self._hint()}"
        )
        raise LockctlError(msg)

    def command_long(self, command: int, *params: float, timeout_s: float = 3.0) -> int | None:
        """Send COMMAND_LONG; return the MAV_RESULT of its COMMAND_ACK or None on timeout."""
        p = [float(v) for v in params] + [0.0] * (7 - len(params))
        self.rx.forget_ack(command)
        self.send_msg(self._conn.mav.command_long_encode(*self.rx.target, command, 0, *p))
        return self.rx.wait_ack(command, timeout_s, self._stop)

    def read_params(
        self, names: tuple[str, ...] = PARAM_NAMES, timeout_s: float = 2.0, settle_s: float = 0.3
    ) -> dict[str, float]:
        """PARAM_REQUEST_READ each name; return what answered within the timeout."""
        return link_params.read(
            self, names, timeout_s=timeout_s, settle_s=settle_s, monotonic=self._mono
        )

    def set_param(self, name: str, value: float, timeout_s: float = 3.0) -> float:
        """PARAM_SET inside ArduSub's documented range; the value read back (see link_params)."""
        return link_params.write(self, name, value, timeout_s=timeout_s)

    def send_timesync(self) -> int:
        """A TIMESYNC request (tc1 = 0, ArduPilot answers at once); its ts1, for the answer."""
        ts1 = self._mono()
        self.send_msg(self._conn.mav.timesync_encode(0, ts1))
        return ts1

    def timesync_answer(self, ts1: int, timeout_s: float) -> int | None:
        """Monotonic ns the answer to the request ``ts1`` arrived, None when none came."""
        return self.rx.timesync_answer(ts1, timeout_s)

    @property
    def target(self) -> tuple[int, int]:
        return self.rx.target

    def encoder(self) -> Any:
        return self._conn.mav

    def _request_streams(self) -> None:
        """SET_MESSAGE_INTERVAL for ATTITUDE and VFR_HUD; older firmware: REQUEST_DATA_STREAM."""
        res = self.command_long(
            mav.MAV_CMD_SET_MESSAGE_INTERVAL,
            mav.MAVLINK_MSG_ID_ATTITUDE,
            1e6 / self._attitude_hz,
            timeout_s=1.0,
        )
        if res == mav.MAV_RESULT_ACCEPTED:
            self.command_long(
                mav.MAV_CMD_SET_MESSAGE_INTERVAL, mav.MAVLINK_MSG_ID_VFR_HUD, 2e5, timeout_s=0.5
            )
            # the sticks the vehicle applies: evidence of another pilot (lockctl.link.sticks)
            self.command_long(
                mav.MAV_CMD_SET_MESSAGE_INTERVAL, mav.MAVLINK_MSG_ID_RC_CHANNELS, 2e5, timeout_s=0.5
            )
            return
        for stream, hz in (
            (mav.MAV_DATA_STREAM_EXTRA1, self._attitude_hz),
            (mav.MAV_DATA_STREAM_EXTRA2, 5),
            (mav.MAV_DATA_STREAM_RC_CHANNELS, 5),
        ):
            msg = self._conn.mav.request_data_stream_encode(*self.rx.target, stream, int(hz), 1)
            self.send_msg(msg)

    # -- observation ----------------------------------------------------------------------------
    def attitude(self) -> ImuRecord | None:
        return self.rx.att

    @property
    def pilot_gain(self) -> float | None:
        """ArduSub's live joystick gain (its PilotGain NAMED_VALUE_FLOAT), None until sent."""
        return self.rx.pilot_gain

    @property
    def vehicle_signs(self) -> bool:
        """The vehicle's heartbeats come signed (MAVLink 2 signing)."""
        return self.rx.vehicle_signs

    @property
    def manual_hz(self) -> float:
        """The rate MANUAL_CONTROL is repeated at (for the session record)."""
        return 1e9 / self._manual_period

    @property
    def command_ttl_ns(self) -> int:
        """A command not refreshed for this long falls back to neutral."""
        return self._ttl

    @property
    def lost_after_ns(self) -> int:
        """The link counts as lost after this long without a heartbeat."""
        return self.rx.lost_after_ns

    def other_gcs(self) -> bool:
        """Another ground station sent MANUAL_CONTROL within the last 5 s."""
        return self.rx.other_gcs()

    def link_ok(self) -> bool:
        return self.rx.link_ok()

    def status(self) -> LinkStatus:
        return self.rx.status(self.url)

    # -- threads ---------------------------------------------------------------------------
    def send_msg(self, msg: Any) -> None:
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
                self.send_msg(
                    self._conn.mav.heartbeat_encode(
                        mav.MAV_TYPE_GCS, mav.MAV_AUTOPILOT_INVALID, 0, 0, mav.MAV_STATE_ACTIVE
                    )
                )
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
                self.rx.check_lost()
                continue
            kind = msg.get_type()
            if kind == "BAD_DATA":
                continue
            stamp = self._clock()
            if self._on_record is not None:
                self._on_record(MavlinkRecord(stamp, False, kind, bytes(msg.get_msgbuf())))
            self.rx.handle(kind, msg, stamp)
            self.rx.check_lost()
