"""Test doubles for the engine tests: a minimal ArduSub over real loopback UDP.

The fake listens (udpin) on a free port, answers like ArduSub (heartbeat,
ATTITUDE, COMMAND_ACK, PARAM_VALUE, modes, arming) and keeps every
MANUAL_CONTROL it receives with its arrival time, so tests can assert what
thrust was asked for and when.
"""

from __future__ import annotations

import os
import socket
import threading
import time

os.environ.setdefault("MAVLINK20", "1")
from pymavlink import mavutil

mav = mavutil.mavlink


def free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


class FakeArduSub:
    def __init__(self, port: int | None = None, params: dict[str, float] | None = None) -> None:
        self.port = port or free_udp_port()
        self.conn = mavutil.mavlink_connection(
            f"udpin:127.0.0.1:{self.port}", source_system=1, source_component=1
        )
        self.params = params or {
            "FS_PILOT_TIMEOUT": 3.0,
            "FS_PILOT_INPUT": 1.0,
            "JS_GAIN_DEFAULT": 0.5,
        }
        self.manual: list[tuple[float, tuple[int, int, int, int]]] = []
        self.armed = False
        self.mode = 19
        self.yaw = 0.1
        self.mute = False  # stop sending (simulates a dead link), still receives
        self.refuse_disarm = False  # answer a disarm with MAV_RESULT_DENIED
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._loop, daemon=True)
        self._thread.start()

    @property
    def url(self) -> str:
        return f"udpout:127.0.0.1:{self.port}"

    def close(self) -> None:
        self._stop.set()
        self._thread.join(2)
        self.conn.close()

    def _send(self, msg: object) -> None:
        if not self.mute and self.conn.clients:
            self.conn.mav.send(msg)

    def forward_other_pilot(self) -> None:
        """A MANUAL_CONTROL as the vehicle forwards it from another ground station."""
        self._send(self.conn.mav.manual_control_encode(1, 0, 0, 500, 0, 0))

    def _loop(self) -> None:
        next_hb = next_att = 0.0
        t0 = time.monotonic()
        while not self._stop.is_set():
            now = time.monotonic()
            if now >= next_hb and (self.conn.clients or self.mute):
                next_hb = now + 1.0
                base = mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | (
                    mav.MAV_MODE_FLAG_SAFETY_ARMED if self.armed else 0
                )
                self._send(
                    self.conn.mav.heartbeat_encode(
                        mav.MAV_TYPE_SUBMARINE, mav.MAV_AUTOPILOT_ARDUPILOTMEGA, base, self.mode, 4
                    )
                )
            if now >= next_att:
                next_att = now + 0.02
                ms = int((now - t0) * 1000)
                self._send(self.conn.mav.attitude_encode(ms, 0.0, 0.0, self.yaw, 0.0, 0.0, 0.0))
            msg = self.conn.recv_match(blocking=True, timeout=0.01)
            if msg is None:
                continue
            kind = msg.get_type()
            if kind == "MANUAL_CONTROL":
                self.manual.append((time.monotonic(), (msg.x, msg.y, msg.z, msg.r)))
            elif kind == "COMMAND_LONG":
                res = mav.MAV_RESULT_ACCEPTED
                if msg.command == mav.MAV_CMD_COMPONENT_ARM_DISARM:
                    if msg.param1 == 0 and self.refuse_disarm:
                        res = mav.MAV_RESULT_DENIED
                    else:
                        self.armed = msg.param1 == 1
                elif msg.command == mav.MAV_CMD_DO_SET_MODE:
                    self.mode = int(msg.param2)
                    next_hb = 0.0
                self._send(self.conn.mav.command_ack_encode(msg.command, res))
            elif kind == "PARAM_REQUEST_READ":
                name = msg.param_id if isinstance(msg.param_id, str) else msg.param_id.decode()
                if name in self.params:
                    self._send(
                        self.conn.mav.param_value_encode(
                            name.encode(),
                            self.params[name],
                            mav.MAV_PARAM_TYPE_REAL32,
                            len(self.params),
                            0,
                        )
                    )


class FakeCamera:
    """A textured target on a plain background, streamed as H.264 RTP to 127.0.0.1:PORT.

    ``offset`` is where the target goes (px from the centre; it moves there 1 px a frame, as
    a real drift would: KCF cannot follow a jump of 10 px), ``covered`` paints it over (the
    track must fail), ``paused`` stops the stream (video stall).  Frames are paced at ``fps``
    in wall time.
    """

    def __init__(self, port: int | None = None, *, fps: float = 30.0, size=(320, 240)) -> None:
        import numpy as np

        from lockctl.sim.rtp import RtpStreamer

        self.port = port or free_udp_port()
        self.w, self.h = size
        self.fps = fps
        self.offset = (0, 0)
        self._pos = (0, 0)
        self.covered = False
        self.paused = False
        self.frames = 0
        rng = np.random.default_rng(7)
        # 10 px blocks: a texture every tracker can follow (pixel noise defeats KCF's peak)
        blocks = rng.integers(70, 230, (6, 6, 3), dtype=np.uint8)
        self._tex = blocks.repeat(10, axis=0).repeat(10, axis=1)
        self._np = np
        self._streamer = RtpStreamer(f"udp://127.0.0.1:{self.port}", self.w, self.h, fps)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._loop, daemon=True)

    @property
    def url(self) -> str:
        return f"rtp://127.0.0.1:{self.port}"

    @property
    def box(self) -> tuple[float, float, float, float]:
        x0 = (self.w - 60) // 2 + self._pos[0]
        y0 = (self.h - 60) // 2 + self._pos[1]
        return (float(x0), float(y0), 60.0, 60.0)

    def render(self):
        img = self._np.full((self.h, self.w, 3), 40, self._np.uint8)
        x, y, _, _ = (int(v) for v in self.box)
        img[y : y + 60, x : x + 60] = 40 if self.covered else self._tex
        return img

    def start(self) -> FakeCamera:
        self._thread.start()
        return self

    def _loop(self) -> None:
        period = 1.0 / self.fps
        nxt = time.monotonic()
        while not self._stop.is_set():
            nxt += period
            if not self.paused:
                pairs = zip(self._pos, self.offset, strict=True)
                self._pos = tuple(p + (o > p) - (o < p) for p, o in pairs)
                self._streamer.send_frame(self.render(), time.time_ns())
                self.frames += 1
            self._stop.wait(max(0.0, nxt - time.monotonic()))

    def close(self) -> None:
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(2)
        self._streamer.close()
