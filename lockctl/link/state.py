"""What the vehicle has told a link: the reader thread's half of
:class:`lockctl.link.vehicle.VehicleLink`.

:meth:`LinkState.handle` takes every parsed frame from the vehicle (on the link's reader
thread) and keeps its heartbeat, mode, armed state, attitude, depth and joystick gain;
it collects the answers the link's requests wait for (COMMAND_ACK, PARAM_VALUE into
``param_cache``, TIMESYNC) under one condition variable, and reports the link's events
(``link_up``, ``link_lost``, ``link_restored``, another ground station) through
``on_event``.  Any thread may read it; the waits take the link's stop event.
"""

from __future__ import annotations

import threading
from collections import deque
from collections.abc import Callable
from typing import Any

from lockctl.link.base import MODE_NAMES, LinkStatus, mav
from lockctl.link.params import ParamCache
from lockctl.link.sticks import StickWatch
from recorder.records import ImuRecord

OTHER_GCS_NS = 5_000_000_000  # another pilot's MANUAL_CONTROL counts this long


class LinkState:
    """The vehicle's side of one link, as the frames it sent describe it."""

    def __init__(
        self,
        *,
        lost_after_ns: int,
        monotonic: Callable[[], int],
        on_attitude: Callable[[ImuRecord], None] | None = None,
        on_event: Callable[[str, dict[str, Any]], None] | None = None,
    ) -> None:
        self.lost_after_ns = lost_after_ns
        self._mono, self._on_attitude, self._on_event = monotonic, on_attitude, on_event
        self.cond = threading.Condition()
        self.target = (1, 1)  # the vehicle's (sysid, compid), from its heartbeat
        self.hb: Any = None  # its last HEARTBEAT
        self.hb_ns = 0  # monotonic ns of that heartbeat (0: none yet)
        self._hb_times: deque[int] = deque(maxlen=10)
        self.att: ImuRecord | None = None
        self.depth = float("nan")
        self.param_cache = ParamCache()
        self.pilot_gain: float | None = None  # ArduSub's live joystick gain (PilotGain)
        self.vehicle_signs = False  # its heartbeats come signed (MAVLink 2 signing)
        self._acks: dict[int, int] = {}
        self._timesync: dict[int, int] = {}  # ts1 sent -> monotonic ns answered
        self._other_gcs_ns = 0
        self.sticks = StickWatch(monotonic)  # RC_CHANNELS against rovlock's own commands
        self._was_ok = self._ever_ok = False
        self._handlers: dict[str, Callable[[Any, int], None]] = {
            "HEARTBEAT": self._heartbeat,
            "ATTITUDE": self._attitude,
            "VFR_HUD": self._vfr_hud,
            "COMMAND_ACK": self._command_ack,
            "PARAM_VALUE": lambda msg, _stamp: self.param_cache.on_value(msg),
            "TIMESYNC": self._timesync_answer,
            "NAMED_VALUE_FLOAT": self._named_value,
            "MANUAL_CONTROL": self._other_pilot,
            "RC_CHANNELS": self.sticks.rc_channels,
        }

    # -- the reader thread ----------------------------------------------------------------
    def handle(self, kind: str, msg: Any, stamp: int) -> None:
        """One parsed frame from the vehicle (``stamp``: its wall-clock receive time)."""
        fn = self._handlers.get(kind)
        if fn is not None:
            fn(msg, stamp)

    def check_lost(self) -> None:
        """``link_lost`` once when the heartbeat has been missing too long."""
        if self._was_ok and not self.link_ok():
            self._was_ok = False
            self._event("link_lost", {"heartbeat_age_s": (self._mono() - self.hb_ns) / 1e9})

    def _heartbeat(self, msg: Any, _stamp: int) -> None:
        if msg.type == mav.MAV_TYPE_GCS or msg.autopilot == mav.MAV_AUTOPILOT_INVALID:
            return  # another GCS, a camera manager, ...: not the vehicle
        src = (msg.get_srcSystem(), msg.get_srcComponent())
        now = self._mono()
        buf = msg.get_msgbuf()  # MAVLink 2 with the "signed" incompat flag
        self.vehicle_signs = len(buf) > 2 and buf[0] == 0xFD and bool(buf[2] & 0x01)
        # a loss the heartbeat's age shows but the reader has not polled for yet (it polls
        # between frames): the watchdog may have seen it, so it is reported with its end
        self.check_lost()
        if not self._was_ok:
            # said before the link counts as up: whoever sees it up (the watchdog clearing
            # LINK LOST, an operator's stop right after) finds the event already recorded
            kind = "link_restored" if self._ever_ok else "link_up"
            self._event(kind, {"sysid": src[0], "compid": src[1]})
            self._was_ok = self._ever_ok = True
        with self.cond:
            self.target, self.hb, self.hb_ns = src, msg, now
            self._hb_times.append(now)
            self.cond.notify_all()

    def _attitude(self, msg: Any, stamp: int) -> None:
        att = ImuRecord(
            stamp,
            msg.roll,
            msg.pitch,
            msg.yaw,
            msg.rollspeed,
            msg.pitchspeed,
            msg.yawspeed,
            int(msg.time_boot_ms),
        )
        self.att = att
        if self._on_attitude is not None:
            self._on_attitude(att)

    def _vfr_hud(self, msg: Any, _stamp: int) -> None:
        self.depth = -float(msg.alt)  # ArduSub reports depth as negative altitude

    def _command_ack(self, msg: Any, _stamp: int) -> None:
        with self.cond:
            self._acks[int(msg.command)] = int(msg.result)
            self.cond.notify_all()

    def _timesync_answer(self, msg: Any, _stamp: int) -> None:
        if msg.tc1 != 0:  # an answer to ours (a tc1 = 0 from the vehicle is its own request)
            with self.cond:
                self._timesync[int(msg.ts1)] = self._mono()
                self.cond.notify_all()

    def _named_value(self, msg: Any, _stamp: int) -> None:
        name = msg.name if isinstance(msg.name, str) else msg.name.decode()
        if name.rstrip("\x00") == "PilotGain":
            self.pilot_gain = float(msg.value)

    def _other_pilot(self, msg: Any, _stamp: int) -> None:
        # we never receive our own frames, so this is another pilot on the same vehicle
        now = self._mono()
        if now - self._other_gcs_ns > OTHER_GCS_NS:
            warning = "another ground station sends MANUAL_CONTROL"
            src = (msg.get_srcSystem(), msg.get_srcComponent())
            self._event("info", {"warning": warning, "sysid": src[0], "compid": src[1]})
        self._other_gcs_ns = now

    def _event(self, kind: str, detail: dict[str, Any]) -> None:
        if self._on_event is not None:
            self._on_event(kind, detail)

    # -- what the requests wait for ---------------------------------------------------------
    def wait_heartbeat(self, timeout_s: float, stop: threading.Event) -> bool:
        deadline = self._mono() + int(timeout_s * 1e9)
        with self.cond:
            while self.hb_ns == 0 and not stop.is_set():
                left = (deadline - self._mono()) / 1e9
                if left <= 0:
                    return False
                self.cond.wait(min(left, 0.1))
        return self.hb_ns != 0

    def forget_ack(self, command: int) -> None:
        """Before a COMMAND_LONG is sent: an old answer to the same command is not its."""
        with self.cond:
            self._acks.pop(command, None)

    def wait_ack(self, command: int, timeout_s: float, stop: threading.Event) -> int | None:
        """The MAV_RESULT of the COMMAND_ACK for ``command``, None on timeout or stop."""
        deadline = self._mono() + int(timeout_s * 1e9)
        with self.cond:
            while command not in self._acks:
                left = (deadline - self._mono()) / 1e9
                if left <= 0 or stop.is_set():
                    return None
                self.cond.wait(min(left, 0.1))
            return self._acks.pop(command)

    def timesync_answer(self, ts1: int, timeout_s: float) -> int | None:
        """Monotonic ns the answer to the request ``ts1`` arrived, None when none came."""
        with self.cond:
            self.cond.wait_for(lambda: ts1 in self._timesync, timeout_s)
            return self._timesync.pop(ts1, None)

    # -- observation ------------------------------------------------------------------------
    def link_ok(self) -> bool:
        return self.hb_ns != 0 and self._mono() - self.hb_ns < self.lost_after_ns

    def other_gcs(self) -> bool:
        """Another ground station sent MANUAL_CONTROL within the last 5 s."""
        return self._other_gcs_ns != 0 and self._mono() - self._other_gcs_ns < OTHER_GCS_NS

    def status(self, url: str) -> LinkStatus:
        hb, att, now, hb_ns = self.hb, self.att, self._mono(), self.hb_ns
        times = list(self._hb_times)
        # one interval is enough for a rate: ArduSub beats at 1 Hz and a check cannot wait long
        rate = (len(times) - 1) / ((times[-1] - times[0]) / 1e9) if len(times) > 1 else 0.0
        num = int(hb.custom_mode) if hb is not None else -1
        nan = float("nan")
        return LinkStatus(
            url=url,
            connected=hb_ns != 0,
            link_ok=self.link_ok(),
            heartbeat_age_s=(now - hb_ns) / 1e9 if hb_ns else float("inf"),
            heartbeat_hz=rate,
            armed=bool(hb and hb.base_mode & mav.MAV_MODE_FLAG_SAFETY_ARMED),
            mode=MODE_NAMES.get(num, str(num)) if hb is not None else "?",
            mode_number=num,
            vehicle_type=int(hb.type) if hb is not None else -1,
            autopilot=int(hb.autopilot) if hb is not None else -1,
            sysid=self.target[0],
            yaw=att.yaw if att else nan,
            roll=att.roll if att else nan,
            pitch=att.pitch if att else nan,
            depth=self.depth,
            attitude_stamp_ns=att.stamp_ns if att else 0,
            other_gcs=self.other_gcs(),
            params=self.param_cache.values(),
            sticks=tuple(self.sticks.evidence()),  # type: ignore[arg-type]
        )
