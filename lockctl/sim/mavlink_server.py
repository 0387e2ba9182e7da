"""The simulator's ArduSub-like MAVLink endpoint over UDP (MAVLink 2, pymavlink codec).

Transport, like BlueOS: ``udpout:HOST:PORT`` (the default, ``udpout:127.0.0.1:14550``) sends
to a ground station listening there; ``udpin:HOST:PORT`` (or ``udp:``) listens and answers.
In both cases every address that sends us a packet is answered too, so a ``udpin`` and a
``udpout`` ground station both work against either.  The socket is our own (not a pymavlink
connection) so that a port in use becomes one clear LockctlError.

Telemetry (encoded in ``mavlink_telemetry.py``; rates from SET_MESSAGE_INTERVAL,
MAV_CMD_SET_MESSAGE_INTERVAL or REQUEST_DATA_STREAM; the defaults are rovlock's, chosen so
a ground station that asks for nothing still gets attitude at 10 Hz): HEARTBEAT 1 Hz;
ATTITUDE; VFR_HUD (alt = -depth); GLOBAL_POSITION_INT (relative_alt = -depth in mm);
SCALED_PRESSURE2 (the Bar30 depth sensor of a BlueROV2: absolute water pressure, fresh
water); SYS_STATUS; NAMED_VALUE_FLOAT "PilotGain"; STATUSTEXT whenever the autopilot has
something to say.

With a signing key every outgoing packet is signed and every unsigned or wrongly signed packet
is dropped (only RADIO_STATUS may come unsigned, as in ArduPilot).
"""

from __future__ import annotations

import errno
import re
import select
import socket
import threading
import time
from collections.abc import Callable
from types import SimpleNamespace

from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from lockctl.errors import LockctlError
from lockctl.sim.ardusub import PARAM_SPEC, ArduSub
from lockctl.sim.mavlink_telemetry import (
    DEFAULT_RATES_HZ,
    SENDABLE,
    STREAMS,
    Telemetry,
    send_telemetry,
)

mav = mavlink2
_SEC = 1_000_000_000
PEER_TTL_NS = 10 * _SEC  # answer an address for this long after its last packet


def parse_mavlink_url(url: str) -> tuple[str, str, int]:
    """``udpout:HOST:PORT`` / ``udpin:HOST:PORT`` / ``udp:HOST:PORT`` -> (kind, host, port)."""
    m = re.fullmatch(r"(udpout|udpin|udp):([A-Za-z0-9_.\-]+):(\d{1,5})", url.strip())
    if m is None:
        msg = f"bad MAVLink URL {url!r}: use udpout:HOST:PORT or udpin:HOST:PORT"
        raise LockctlError(msg)
    kind, host, port_text = m.groups()
    port = int(port_text)
    if not 0 <= port <= 65535 or (kind == "udpout" and port == 0):
        msg = f"bad MAVLink URL {url!r}: port out of range"
        raise LockctlError(msg)
    return ("udpin" if kind == "udp" else kind), host, port


class MavlinkServer:
    """ArduSub's MAVLink face; ``start()`` runs a thread, ``stop()`` ends it."""

    def __init__(
        self,
        url: str,
        autopilot: ArduSub,
        lock: threading.Lock,
        telemetry: Callable[[], Telemetry],
        *,
        signing_key: bytes | None = None,
        clock: Callable[[], int] = time.monotonic_ns,
        on_packet: Callable[[str, bytes], None] | None = None,
    ) -> None:
        self.kind, host, port = parse_mavlink_url(url)
        self.autopilot, self.lock, self.telemetry, self.clock = autopilot, lock, telemetry, clock
        self.on_packet = on_packet  # ("in"|"out", raw frame), e.g. for a recorder
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            if self.kind == "udpin":
                self.sock.bind((host, port))
                self.dest: tuple[str, int] | None = None
            else:
                self.sock.bind(("0.0.0.0", 0))
                self.dest = (socket.gethostbyname(host), port)
        except OSError as exc:
            self.sock.close()
            why = "address in use" if exc.errno == errno.EADDRINUSE else exc.strerror or str(exc)
            msg = f"cannot open MAVLink {url}: {why}"
            raise LockctlError(msg) from exc
        self.sock.setblocking(False)
        self.port = self.sock.getsockname()[1]
        self._peers: dict[tuple[str, int], int] = {}
        sysid = int(autopilot.params["SYSID_THISMAV"])
        # pymavlink's encoder writes each packed message to a "file": ours sends it to the peers
        sink = SimpleNamespace(write=lambda buf: self._send_raw(bytes(buf)))
        self.mav = mav.MAVLink(sink, srcSystem=sysid, srcComponent=1)
        self.mav.robust_parsing = True
        if signing_key is not None:
            s = self.mav.signing
            s.secret_key, s.sign_outgoing, s.link_id = signing_key, True, 0
            s.allow_unsigned_callback = _allow_unsigned
            s.timestamp = int((max(time.time(), 1420070400) - 1420070400) * 100_000)
        self.boot_ns = clock()
        self._intervals = {m: int(_SEC / hz) for m, hz in DEFAULT_RATES_HZ.items()}
        self._due: dict[int, int] = {m: self.boot_ns for m in self._intervals}
        self.refused = 0  # packets dropped for a missing or bad signature
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    # -- lifecycle ------------------------------------------------------------------------
    def start(self) -> None:
        self._thread = threading.Thread(target=self._run, name="sim-mavlink", daemon=True)
        self._thread.start()

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=2.0)
        self.sock.close()

    def _run(self) -> None:
        while not self._stop.is_set():
            now = self.clock()
            wait = max(0.0, min(min(self._due.values()) - now, 50_000_000) / _SEC)
            ready, _, _ = select.select([self.sock], [], [], wait)
            if ready:
                self._receive()
            self.poll(self.clock())

    # -- I/O ----------------------------------------------------------------------------------
    def _send_raw(self, buf: bytes) -> None:
        now = self.clock()
        targets = {a for a, seen in self._peers.items() if now - seen < PEER_TTL_NS}
        if self.dest is not None:
            targets.add(self.dest)
        for addr in targets:
            try:
                self.sock.sendto(buf, addr)
            except OSError:
                pass  # nobody listening (ECONNREFUSED) is normal for UDP telemetry
        if self.on_packet is not None:
            self.on_packet("out", buf)

    def _receive(self) -> None:
        for _ in range(64):
            try:
                data, addr = self.sock.recvfrom(65535)
            except (BlockingIOError, InterruptedError):
                return
            except OSError:
                continue  # ICMP port unreachable from a peer that went away
            self._peers[addr] = self.clock()
            if self.on_packet is not None:
                self.on_packet("in", data)
            for msg in self.mav.parse_buffer(data) or []:
                if msg.get_type() == "BAD_DATA":
                    if "signature" in str(getattr(msg, "reason", "")):
                        self.refused += 1
                    continue
                self.handle(msg)

    # -- periodic telemetry ---------------------------------------------------------------
    def poll(self, now: int) -> None:
        with self.lock:
            texts = self.autopilot.pop_texts()
        for severity, text in texts:
            self.mav.statustext_send(severity, text.encode()[:50])
        due = [m for m, t in self._due.items() if t <= now and self._intervals.get(m, 0) > 0]
        if not due:
            return
        telem = self.telemetry()
        for msg_id in due:
            interval = self._intervals[msg_id]
            self._due[msg_id] = max(self._due[msg_id] + interval, now - interval)
            self.send_message(msg_id, telem, now)

    def send_message(self, msg_id: int, t: Telemetry, now: int) -> bool:
        """Send one message of the kinds we have; False for a kind we do not send."""
        boot_ms = (now - self.boot_ns) // 1_000_000 & 0xFFFFFFFF
        return send_telemetry(
            self.mav, msg_id, t, boot_ms=boot_ms, ap=self.autopilot, lock=self.lock
        )

    # -- incoming -------------------------------------------------------------------------
    def handle(self, msg: mavlink2.MAVLink_message) -> None:
        kind = msg.get_type()
        now = self.clock()
        me = int(self.autopilot.params["SYSID_THISMAV"])
        target = getattr(msg, "target_system", me)
        if kind == "MANUAL_CONTROL":
            with self.lock:
                self.autopilot.manual_control(
                    msg.x, msg.y, msg.z, msg.r, now, sysid=msg.get_srcSystem(), target=msg.target
                )
            return
        if kind == "HEARTBEAT":
            if msg.type == mav.MAV_TYPE_GCS:
                with self.lock:
                    self.autopilot.gcs_heartbeat(now, sysid=msg.get_srcSystem())
            return
        if target not in (0, me):
            return  # addressed to another system
        if kind == "COMMAND_LONG":
            self._command(msg)
        elif kind == "SET_MODE":
            ok = self._set_mode(msg.base_mode, msg.custom_mode)
            result = mav.MAV_RESULT_ACCEPTED if ok else mav.MAV_RESULT_FAILED
            # ArduPilot answers SET_MODE with an ACK carrying the message id as the command
            self.mav.command_ack_send(mav.MAVLINK_MSG_ID_SET_MODE, result)
        elif kind == "REQUEST_DATA_STREAM":
            ids = (
                [m for ms in STREAMS.values() for m in ms]
                if msg.req_stream_id == mav.MAV_DATA_STREAM_ALL
                else list(STREAMS.get(msg.req_stream_id, ()))
            )
            for m in ids:
                rate = msg.req_message_rate if msg.start_stop else 0
                self._set_interval(m, int(_SEC / rate) if rate > 0 else 0, now)
        elif kind == "PARAM_REQUEST_READ":
            names = list(PARAM_SPEC)
            name = msg.param_id if msg.param_index < 0 else None
            if name is None and 0 <= msg.param_index < len(names):
                name = names[msg.param_index]
            if name in PARAM_SPEC:
                self._send_param(name)
        elif kind == "TIMESYNC" and msg.tc1 == 0:
            # a request: ArduPilot answers at once with its own clock (ns) and the ts1 asked,
            # which is how a ground station measures the round trip
            self.mav.timesync_send(max(now, 1), msg.ts1)
        elif kind == "MISSION_REQUEST_LIST":
            # no missions in a pool: answering at once spares a ground station its retries
            self.mav.mission_count_send(
                msg.get_srcSystem(), msg.get_srcComponent(), 0, msg.mission_type
            )
        elif kind == "PARAM_REQUEST_LIST":
            for name in PARAM_SPEC:
                self._send_param(name)
        elif kind == "PARAM_SET":
            with self.lock:
                ok = self.autopilot.set_param(msg.param_id, msg.param_value)
            if ok:
                self._send_param(msg.param_id)

    def _send_param(self, name: str) -> None:
        names = list(PARAM_SPEC)
        with self.lock:
            value = self.autopilot.params[name]
        self.mav.param_value_send(
            name.encode(), value, PARAM_SPEC[name][1], len(names), names.index(name)
        )

    def _set_interval(self, msg_id: int, interval_ns: int, now: int) -> None:
        if interval_ns < 0:  # -1: disable
            interval_ns = 0
        self._intervals[msg_id] = interval_ns
        self._due[msg_id] = now

    def _set_mode(self, base_mode: int, custom_mode: int) -> bool:
        if not base_mode & mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
            return False
        state = self.telemetry().state
        with self.lock:
            return self.autopilot.set_mode(int(custom_mode), state)

    def _command(self, msg: mavlink2.MAVLink_message) -> None:
        cmd, now = msg.command, self.clock()
        result = mav.MAV_RESULT_ACCEPTED
        if cmd == mav.MAV_CMD_COMPONENT_ARM_DISARM:
            state = self.telemetry().state
            with self.lock:
                if msg.param1 == 1:
                    self.autopilot.arm(state, now)
                elif msg.param1 == 0:
                    self.autopilot.disarm("GCS command")
                else:
                    result = mav.MAV_RESULT_DENIED
        elif cmd == mav.MAV_CMD_DO_SET_MODE:
            if not self._set_mode(int(msg.param1), int(msg.param2)):
                result = mav.MAV_RESULT_FAILED
        elif cmd == mav.MAV_CMD_SET_MESSAGE_INTERVAL:
            interval_us = msg.param2
            msg_id = int(msg.param1)
            if interval_us == 0:
                hz = DEFAULT_RATES_HZ.get(msg_id, 0.0)
                self._set_interval(msg_id, int(_SEC / hz) if hz else 0, now)
            else:
                self._set_interval(msg_id, int(interval_us * 1000) if interval_us > 0 else 0, now)
        elif cmd in (mav.MAV_CMD_REQUEST_MESSAGE, mav.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES):
            wanted = (
                int(msg.param1)
                if cmd == mav.MAV_CMD_REQUEST_MESSAGE
                else mav.MAVLINK_MSG_ID_AUTOPILOT_VERSION
            )
            if wanted not in SENDABLE:
                result = mav.MAV_RESULT_UNSUPPORTED
            self.mav.command_ack_send(cmd, result)
            if result == mav.MAV_RESULT_ACCEPTED:
                self.send_message(wanted, self.telemetry(), now)
            return
        else:
            result = mav.MAV_RESULT_UNSUPPORTED
        self.mav.command_ack_send(cmd, result)


def _allow_unsigned(_mav: object, msg_id: int) -> bool:
    """ArduPilot lets only radio status through unsigned (radios cannot sign)."""
    return msg_id in (mav.MAVLINK_MSG_ID_RADIO_STATUS, mav.MAVLINK_MSG_ID_RADIO)
