"""The engine's simulator side: ``--vehicle sim`` over real UDP on 127.0.0.1, and truth.

The built-in simulator is started as :class:`lockctl.sim.vehicle.SimVehicle` in a child
process (:class:`SimProcess`) and talked to exactly like a BlueROV2: MAVLink on a UDP port
(it sends ``udpout`` to the engine's ``udpin``), H.264 RTP video on another.  Nothing in
the engine takes a shortcut through the process; only the ground truth (the oracle
tracker, ``/sim/truth`` and the camera's intrinsics) is read through :class:`SimBridge`,
since a real vehicle has none.
"""

from __future__ import annotations

import math
import socket
import subprocess
import sys
import threading
from typing import TYPE_CHECKING, Any

from lockctl.errors import LockctlError
from lockctl.geometry import Box
from lockctl.video.frames import VideoFrame
from recorder.records import CameraInfoRecord, TruthRecord

if TYPE_CHECKING:
    from lockctl.sim.config import SimConfig
    from lockctl.sim.world import Truth

#: ``python -m`` target of the child (lockctl/engine/simchild.py)
CHILD_MODULE = "lockctl.engine.simchild"


def free_udp_port(host: str = "127.0.0.1") -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind((host, 0))
        return int(s.getsockname()[1])


class SimProcess:
    """SimVehicle in a child process, the part of the machine a real vehicle would be.

    Rendering the pool is CPU work under the GIL: in the engine's process it would steal the
    tracker's time and distort every latency and frame rate measured.  The child talks to
    the engine only over UDP, like a BlueROV2; the pipe carries nothing but ground truth
    (which a real vehicle has none of) and start/stop.
    """

    def __init__(
        self, config: SimConfig, mavlink: str, video: str, signing_key: str | None
    ) -> None:
        self.config = config
        self._args = (config, mavlink, video, signing_key)
        self._conn: Any = None
        self._proc: subprocess.Popen[bytes] | None = None
        self._lock = threading.Lock()
        self._alive = False
        self._stopped = False

    def start(self, timeout_s: float = 60.0) -> None:
        """A fresh interpreter (``python -m lockctl.engine.simchild FD``): no fork of a
        threaded process, and no re-import of the caller's main module as multiprocessing
        would do."""
        from multiprocessing.connection import Connection

        mine, theirs = socket.socketpair()
        self._proc = subprocess.Popen(
            [sys.executable, "-m", CHILD_MODULE, str(theirs.fileno())],
            pass_fds=(theirs.fileno(),),
            stdin=subprocess.DEVNULL,
        )
        theirs.close()
        self._conn = Connection(mine.detach())
        try:
            self._conn.send(self._args)
            if not self._conn.poll(timeout_s):
                msg = f"the simulator did not start within {timeout_s:g} s"
                raise LockctlError(msg)
            ok, value = self._conn.recv()
        except (EOFError, OSError):
            ok, value = False, "its process ended"
        except LockctlError:
            self.stop()
            raise
        if not ok:
            self.stop()
            msg = f"the simulator failed to start: {value}"
            raise LockctlError(msg)
        self._alive = True

    def call(self, name: str, *args: Any) -> Any:
        """Call ``name`` (dotted, e.g. ``mavlink.stop``) on the SimVehicle in the child."""
        with self._lock:
            if not self._alive:
                msg = "the simulator is not running"
                raise LockctlError(msg, status=1)
            try:
                self._conn.send((name, args))
                if not self._conn.poll(5.0):
                    msg = f"the simulator did not answer {name}()"
                    raise LockctlError(msg)
                ok, value = self._conn.recv()
            except (EOFError, OSError):
                self._alive = False
                msg = "the simulator process ended"
                raise LockctlError(msg, status=1) from None
        if not ok:
            raise LockctlError(str(value))
        return value

    def truth(self) -> Truth:
        return self.call("truth")  # type: ignore[no-any-return]

    def frame_truth(self, rtp_ts: int) -> Truth | None:
        return self.call("frame_truth", rtp_ts)  # type: ignore[no-any-return]

    def set_disturbance(self, name: str) -> None:
        self.call("set_disturbance", name)

    def ended(self) -> int | None:
        """The child's exit status once it has ended by itself (killed: minus the signal
        number), None while it runs (or before it started)."""
        proc = self._proc
        return proc.poll() if proc is not None and not self._stopped else None

    def stop(self) -> None:
        self._stopped = True  # from here on its end is ours, not a fault
        if self._alive:
            try:
                self.call("stop")
            except LockctlError:
                pass
            self._alive = False
        proc = self._proc
        if proc is not None:
            try:
                proc.wait(5)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait(2)
        if self._conn is not None:
            self._conn.close()
            self._conn = None


def start_sim(
    *, object: str, disturbance: str, seed: int, signing_key: str | None
) -> tuple[SimProcess, str, str]:
    """A simulator (not started yet) and the link and video URLs to reach it."""
    from lockctl.sim.config import SimConfig

    mport, vport = free_udp_port(), free_udp_port()
    sim_cfg = SimConfig(object=object, disturbance=disturbance, seed=seed)
    sim = SimProcess(sim_cfg, f"udpout:127.0.0.1:{mport}", f"udp://127.0.0.1:{vport}", signing_key)
    return sim, f"udpin:127.0.0.1:{mport}", f"rtp://127.0.0.1:{vport}"


def truth_pose(t: Truth) -> tuple[float, float, float, float, float, float]:
    """(x, y, z, roll, pitch, yaw) of a simulator Truth."""
    return (float(t.x), float(t.y), float(t.z), float(t.roll), float(t.pitch), float(t.yaw))


class SimBridge:
    """What only the simulator knows, for the engine: the truth of a frame, the oracle
    tracker's box, the camera's intrinsics."""

    def __init__(self, sim: SimProcess) -> None:
        self.sim = sim

    def frame_truth(self, vf: VideoFrame | None) -> Truth:
        """The truth of the very picture ``vf`` (by its RTP timestamp) where the simulator
        still has it, else the truth now."""
        if vf is not None and vf.rtp_ts >= 0:
            t = self.sim.frame_truth(vf.rtp_ts)
            if t is not None:
                return t
        return self.sim.truth()

    def truth_record(self, vf: VideoFrame) -> TruthRecord:
        """``/sim/truth`` for a received frame, stamped with the frame's stamp."""
        t = self.frame_truth(vf)
        box = (float(t.box.x), float(t.box.y), float(t.box.w), float(t.box.h)) if t.box else None
        return TruthRecord(
            vf.stamp_ns,
            vf.seq,
            *truth_pose(t),
            bool(t.visible),
            box or (0.0, 0.0, 0.0, 0.0),
            str(t.phase or ""),
        )

    def oracle(self, vf: VideoFrame | None) -> Box | None:
        """The truth tracker's answer: the true box of the picture being stepped."""
        t = self.frame_truth(vf)
        return Box(*t.box) if t.box is not None and t.visible else None

    def truth_now(self) -> Truth:
        """The simulator's truth now (the pose and the true box)."""
        return self.sim.truth()

    def truth_box(self) -> Box | None:
        """The true target box now (None out of view)."""
        box = self.sim.truth().box
        return Box(*box) if box is not None else None

    def camera_info(self, vf: VideoFrame) -> CameraInfoRecord:
        """The simulator's pinhole camera: square pixels, centred, from its horizontal FOV."""
        w, h = int(vf.width), int(vf.height)
        f = (w / 2.0) / math.tan(math.radians(float(self.sim.config.hfov_deg)) / 2.0)
        k = (f, 0.0, w / 2.0, 0.0, f, h / 2.0, 0.0, 0.0, 1.0)
        return CameraInfoRecord(vf.stamp_ns, w, h, k, (0.0, 0.0, 0.0, 0.0, 0.0))
