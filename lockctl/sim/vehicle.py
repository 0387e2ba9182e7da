"""SimVehicle: the simulated BlueROV2 as a vehicle on the network, the way BlueOS presents one.

Three threads around one lock:

- ``sim-world`` steps the world at the fixed physics rate in virtual time and, each
  frame period, renders the camera.  With ``realtime=True`` virtual time is paced by the wall
  clock; when rendering falls behind by more than a frame the late frame is skipped (counted in
  ``stats``) rather than letting virtual time drift from the wall clock, as a real camera
  drops frames rather than slowing the world down.
- ``sim-video`` encodes the rendered frames to H.264 and sends them as RTP (``rtp.py``);
  encoding runs beside the physics so a slow encode never stalls the autopilot.
- ``sim-mavlink`` is the ArduSub-like endpoint (``mavlink_server.py``).

The autopilot and the MAVLink endpoint run on the simulator's virtual clock (nanoseconds since
the vehicle booted), so the pilot-input failsafe and the telemetry rates count simulated time:
with ``realtime=True`` that is wall-clock time.

The world is ``lockctl.sim.world.World`` by default; ``world_factory`` exists so the engine
(or a test) can hand in a world it built itself.
"""

from __future__ import annotations

import queue
import threading
import time
from collections import OrderedDict
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from lockctl.errors import LockctlError
from lockctl.signing import load_signing_key
from lockctl.sim.ardusub import ArduSub, VehicleState
from lockctl.sim.config import SimConfig
from lockctl.sim.mavlink_server import (
    MavlinkServer,
    Telemetry,
    parse_mavlink_url,
)
from lockctl.sim.physics import NEUTRAL_THRUST, Thrust
from lockctl.sim.rtp import AccessUnit, RtpStreamer, parse_video_url

_SEC = 1_000_000_000
TRUTH_FRAMES = 300  # frame truths kept for frame_truth(): 10 s at 30 fps


def sense(world: Any) -> tuple[Telemetry, VehicleState]:
    """What the autopilot's sensors read from the world: attitude and rates (ATTITUDE), and
    heading, depth, climb rate and body velocities (the autopilot's input)."""
    state = world.autopilot_input()
    roll, pitch, yaw, p, q, r = world.attitude()
    return Telemetry(roll, pitch, yaw, p, q, r, state), state


def _default_world(config: SimConfig) -> Any:
    from lockctl.sim.world import World

    return World(config)


class SimVehicle:
    """World + ArduSub + MAVLink endpoint + RTP streamer; see the module docstring."""

    def __init__(
        self,
        config: SimConfig,
        *,
        mavlink: str = "udpout:127.0.0.1:14550",
        video: str | None = "udp://127.0.0.1:5600",
        signing_key: Path | str | bytes | None = None,
        realtime: bool = True,
        params: Mapping[str, float] | None = None,
        world_factory: Callable[[SimConfig], Any] = _default_world,
        on_access_unit: Callable[[AccessUnit], None] | None = None,
        on_frame: Callable[[int, int, np.ndarray], None] | None = None,
    ) -> None:
        self.config = config
        self.realtime = realtime
        parse_mavlink_url(mavlink)  # bad URLs fail at once, before the world is built
        if video:
            parse_video_url(video)
        key = load_signing_key(signing_key) if isinstance(signing_key, Path | str) else signing_key
        self._lock = threading.Lock()
        self._now_ns = 0  # virtual time since boot; written by sim-world only
        self.autopilot = ArduSub(params, boot_ns=0)
        self._thrust: Thrust = NEUTRAL_THRUST
        self._on_frame = on_frame
        # sockets first: a port in use is reported before the (slower) world is built
        self.streamer = (
            RtpStreamer(
                video,
                config.width,
                config.height,
                config.fps,
                seed=config.seed,
                on_access_unit=on_access_unit,
            )
            if video
            else None
        )
        try:
            self.mavlink = MavlinkServer(
                mavlink,
                self.autopilot,
                self._lock,
                self._telemetry,
                signing_key=key,
                clock=self.clock,
            )
        except LockctlError:
            if self.streamer is not None:
                self.streamer.close()
            raise
        try:
            self.world = world_factory(config)
        except BaseException:
            self._close_sockets()
            raise
        self._frames: queue.Queue[tuple[int, int, np.ndarray] | None] = queue.Queue(maxsize=2)
        self._stop = threading.Event()
        self._threads: list[threading.Thread] = []
        self._started = self._stopped = False
        self._error: BaseException | None = None
        self.frames_rendered = self.frames_skipped = self.frames_dropped = 0
        self._pending_disturbance: str | None = None
        self._truth_lock = threading.Lock()
        self._frame_truths: OrderedDict[int, Any] = OrderedDict()

    # -- clocks and state -----------------------------------------------------------------------
    def clock(self) -> int:
        """Virtual nanoseconds since boot (the autopilot's and the endpoint's clock)."""
        return self._now_ns

    @property
    def sdp(self) -> str:
        """The SDP a receiver needs for the video (empty without video)."""
        return self.streamer.sdp() if self.streamer is not None else ""

    @property
    def mavlink_port(self) -> int:
        """The local UDP port of the MAVLink endpoint (the bound one for ``udpin:HOST:0``)."""
        return self.mavlink.port

    def truth(self) -> Any:
        """A copy of the ground truth (``world.truth()``), consistent with one physics step."""
        with self._lock:
            return self.world.truth()

    def frame_truth(self, rtp_ts: int) -> Any | None:
        """The ground truth at the instant the frame with this RTP timestamp was rendered
        (``VideoFrame.rtp_ts`` on the receiving side), or None when it is no longer kept
        (the last ``TRUTH_FRAMES`` frames are) or was never sent.  This is the truth of the
        very picture a tracker saw, where ``truth()`` is the truth now."""
        with self._truth_lock:
            return self._frame_truths.get(rtp_ts & 0xFFFFFFFF)

    def set_disturbance(self, name: str) -> None:
        """Change the disturbance series; applied by the world thread before its next step."""
        if not hasattr(self.world, "set_disturbance"):
            msg = "this world cannot change its disturbance while running"
            raise LockctlError(msg)
        SimConfig(disturbance=name)  # validates the name: LockctlError with the reason
        self._pending_disturbance = name

    @property
    def stats(self) -> dict[str, int]:
        s = self.streamer
        return {
            "time_ns": self._now_ns,
            "frames_rendered": self.frames_rendered,
            "frames_skipped": self.frames_skipped,  # late: not rendered
            "frames_dropped": self.frames_dropped,  # rendered, encoder busy
            "frames_sent": s.frames if s else 0,
            "rtp_packets": s.packets if s else 0,
            "rtp_bytes": s.bytes if s else 0,
            "mavlink_refused": self.mavlink.refused,
        }

    @property
    def error(self) -> BaseException | None:
        """The exception that ended a simulator thread, if any."""
        return self._error

    def _telemetry(self) -> Telemetry:
        with self._lock:
            telem, _ = sense(self.world)
            return telem._replace(throttle=self._thrust.heave)

    # -- lifecycle -------------------------------------------------------------------------------
    def start(self) -> None:
        if self._started:
            return
        self._started = True
        self._threads = [
            threading.Thread(target=self._guard(self._run_world), name="sim-world", daemon=True)
        ]
        if self.streamer is not None:
            self._threads.append(
                threading.Thread(target=self._guard(self._run_video), name="sim-video", daemon=True)
            )
        for t in self._threads:
            t.start()
        self.mavlink.start()

    def stop(self) -> None:
        """Stop the threads and close the sockets; idempotent."""
        if self._stopped:
            return
        self._stopped = True
        self._stop.set()
        with self._lock:
            self.autopilot.disarm("simulator stopped")  # nothing moves once we are gone
        try:
            self._frames.put_nowait(None)
        except queue.Full:
            pass
        for t in self._threads:
            t.join(timeout=3.0)
        self.mavlink.stop()
        self._close_sockets()

    def _close_sockets(self) -> None:
        self.mavlink.sock.close()
        if self.streamer is not None:
            self.streamer.close()

    def __enter__(self) -> SimVehicle:
        self.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()

    def _guard(self, body: Callable[[], None]) -> Callable[[], None]:
        def run() -> None:
            try:
                body()
            except BaseException as exc:  # noqa: BLE001 - kept for the owner, the thread ends
                self._error = exc
                self._stop.set()

        return run

    # -- threads ----------------------------------------------------------------------------
    def _run_world(self) -> None:
        cfg = self.config
        step_ns, frame_ns = cfg.physics_step_ns, cfg.frame_period_ns
        next_frame = 0
        wall0 = time.monotonic_ns()
        while not self._stop.is_set():
            if self._now_ns >= next_frame:
                late = self.realtime and time.monotonic_ns() - wall0 - self._now_ns > frame_ns
                if self.streamer is None and self._on_frame is None:
                    pass  # nobody looks: spare the CPU of rendering
                elif late:
                    self.frames_skipped += 1
                else:
                    self._render(self._now_ns)
                next_frame += frame_ns
            if self._pending_disturbance is not None:
                name, self._pending_disturbance = self._pending_disturbance, None
                with self._lock:
                    self.world.set_disturbance(name)
            # up to one physics step, but never past a frame time: each frame is rendered at
            # its exact instant (the world keeps its own fixed physics sub-steps)
            dt_ns = min(step_ns, next_frame - self._now_ns)
            with self._lock:
                _, state = sense(self.world)
                self._thrust = self.autopilot.output(state, dt_ns / _SEC, self._now_ns)
                self.world.step(dt_ns / _SEC, self._thrust)
                self._now_ns = int(self.world.time_ns)
            if self.realtime:
                ahead = self._now_ns - (time.monotonic_ns() - wall0)
                if ahead > 0:
                    self._stop.wait(ahead / _SEC)  # pacing to the wall clock

    def _render(self, stamp_ns: int) -> None:
        # Outside the lock: only this thread changes the world, and a render takes long
        # enough that holding the lock would delay telemetry and commands.
        img = self.world.render()
        if self.streamer is not None:
            truth = self.world.truth()
            with self._truth_lock:
                self._frame_truths[self.streamer.packetizer.timestamp(stamp_ns)] = truth
                while len(self._frame_truths) > TRUTH_FRAMES:
                    self._frame_truths.popitem(last=False)
        self.frames_rendered += 1
        seq = self.frames_rendered - 1
        if self._on_frame is not None:
            self._on_frame(seq, stamp_ns, img)
        if self.streamer is None:
            return
        try:
            self._frames.put_nowait((seq, stamp_ns, img))
        except queue.Full:
            self.frames_dropped += 1

    def _run_video(self) -> None:
        assert self.streamer is not None
        while True:
            item = self._frames.get()
            if item is None or self._stop.is_set():
                return
            _, stamp_ns, img = item
            self.streamer.send_frame(img, stamp_ns)
