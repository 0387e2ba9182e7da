"""A fake lockctl Engine for the UI tests: the same API, no threads, no timing.

Frames come from a generated image (a pool-blue gradient, a lit "structure" that
drifts with the frame number), so every test and snapshot sees the same pixels.
Time only moves when the test calls :meth:`FakeEngine.advance`; each call makes one
new frame and, while locked, one deviation and command from the real controller.
Every call of the API is logged in ``calls`` so tests can assert what the UI asked.
"""

from __future__ import annotations

import math
import threading
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from lockctl.core.control import DEFAULT_GAINS, NEUTRAL, Controller, Gains
from lockctl.core.deviation import Deviation, compute_deviation
from lockctl.engine import EngineSnapshot
from lockctl.errors import LockctlError
from lockctl.geometry import Box
from recorder.naming import next_free_path

W, H = 640, 480


@dataclass(frozen=True)
class FakeConfig:
    """The fields of EngineConfig the UI reads (EngineConfig itself works as well)."""

    vehicle: str = "sim"
    video: str | None = None
    out_dir: Path = Path("recordings")
    tracker: str = "csrt"
    object: str = "s"
    disturbance: str = "no"
    gains: Gains = DEFAULT_GAINS
    seed: int = 0


def target_box(seq: int) -> Box:
    """Where the structure is in frame ``seq``: a slow figure of eight."""
    return Box(260.0 + 40.0 * math.sin(seq / 9.0), 170.0 + 25.0 * math.sin(seq / 7.0), 120.0, 110.0)


def make_frame(seq: int) -> np.ndarray:
    """A deterministic BGR frame: gradient water, floor line, the structure."""
    rows = np.linspace(0.0, 1.0, H, dtype=np.float32)[:, None]
    cols = np.linspace(0.0, 1.0, W, dtype=np.float32)[None, :]
    img = np.empty((H, W, 3), dtype=np.uint8)
    img[..., 0] = (170 - 80 * rows + 20 * cols).astype(np.uint8)  # blue
    img[..., 1] = (120 - 50 * rows + 10 * cols).astype(np.uint8)  # green
    img[..., 2] = (30 + 20 * rows + 0 * cols).astype(np.uint8)  # red
    img[400:, :] = (60, 90, 110)  # the pool floor
    b = target_box(seq)
    x0, y0, x1, y1 = int(b.x), int(b.y), int(b.x + b.w), int(b.y + b.h)
    img[y0:y1, x0:x1] = (40, 180, 230)  # orange-yellow beams
    img[y0 + 20 : y1 - 20, x0 + 20 : x1 - 20] = (90, 60, 30)  # the gap between beams
    return img


@dataclass
class FakeEngine:
    config: Any = field(default_factory=FakeConfig)
    calls: list[tuple[str, tuple[Any, ...]]] = field(default_factory=list)
    state: str = "idle"
    armed: bool = False
    mode: str = "MANUAL"
    link_ok: bool = True
    alerts: tuple[str, ...] = ()
    coasting: bool = False  # the coast policy's pause (EngineSnapshot.coasting)
    seq: int = -1
    started: bool = False
    closed: bool = False
    start_error: str = ""  # start() raises LockctlError with it when set
    fail: dict[str, str] = field(default_factory=dict)  # method -> error to raise
    gate: threading.Event | None = None  # mark() waits on it: a slow call in the UI's queue
    preflight: Any = None  # like lockctl.link.preflight.Preflight: .checks() -> list of Check

    def __post_init__(self) -> None:
        self.tracker = self.config.tracker
        self.object = self.config.object
        self.disturbance = self.config.disturbance
        self.gains = self.config.gains
        self.ref_box: Box | None = None
        self.box: Box | None = None
        self.deviation: Deviation | None = None
        self.command = NEUTRAL
        self.recording: str | None = None
        self.rec_frames = 0
        self.finished: list[str] = []  # recordings finished, in order
        self.controller = Controller(self.gains)
        self._latest: tuple[int, np.ndarray] | None = None
        self._lock = threading.Lock()  # the UI calls from its command thread

    # -- the API ------------------------------------------------------------------------
    def _log(self, name: str, *args: Any) -> None:
        with self._lock:
            self.calls.append((name, args))
        if name in self.fail:
            raise LockctlError(self.fail[name])

    def called(self, name: str) -> list[tuple[Any, ...]]:
        with self._lock:
            return [args for n, args in self.calls if n == name]

    def start(self) -> None:
        self._log("start")
        if self.start_error:
            raise LockctlError(self.start_error)
        self.started = True
        self.advance()

    def close(self) -> None:
        self._log("close")
        if not self.closed:
            self.command = NEUTRAL
            self._finish()
            self.state = "stopped"
            self.closed = True

    def snapshot(self) -> EngineSnapshot:
        # the real snapshot type: the fake differs in behaviour only, never in what it reports
        rec = self.recording if self.recording else self._next_name()
        return EngineSnapshot(
            state=self.state,
            vehicle="built-in simulator" if self.config.vehicle == "sim" else self.config.vehicle,
            link_ok=self.link_ok,
            armed=self.armed,
            mode=self.mode,
            yaw=0.25,
            depth=1.5,
            heartbeat_age_s=0.4,
            tracker=self.tracker,
            processed_fps=30.0 if self.state == "locked" else 0.0,
            latency_ms=4.0,
            frame_seq=self.seq,
            frame_size=(W, H),
            ref_box=self.ref_box,
            box=self.box,
            deviation=self.deviation,
            command=self.command,
            recording=rec,
            rec_duration_s=self.rec_frames / 30.0,
            rec_bytes=self.rec_frames * 61_000,
            rec_frames=self.rec_frames,
            rec_drops=0,
            alerts=self.alerts,
            object=self.object,
            disturbance=self.disturbance,
            gains=self.gains,
            preflight=tuple((c.name, c.status) for c in self.preflight.checks())
            if self.preflight is not None
            else (),
            coasting=self.coasting,
        )

    def latest_frame(self) -> tuple[int, np.ndarray] | None:
        return self._latest  # one reference: seq and pixels always belong together

    def start_lock(self, box: Box) -> None:
        self._log("start_lock", box)
        if not box.is_valid() or not box.inside(W, H):
            msg = f"box {tuple(box)} is not inside the {W}x{H} frame"
            raise LockctlError(msg)
        self._finish()
        self.ref_box, self.box = box, box
        self.state = "locked"
        self.recording = self._next_name()
        self.controller.reset()

    def stop_lock(self, reason: str = "operator") -> None:
        self._log("stop_lock", *([reason] if reason != "operator" else []))
        self.command = NEUTRAL
        self.state = "idle"
        self._finish()

    def estop(self) -> None:
        self._log("estop")
        self.command = NEUTRAL
        self.armed = False
        self.state = "idle"
        self._finish()

    def arm(self) -> None:
        self._log("arm")
        self.armed = True

    def disarm(self) -> None:
        self._log("disarm")
        self.armed = False

    def set_mode(self, name: str) -> None:
        self._log("set_mode", name)
        self.mode = name

    def set_gains(self, gains: Gains) -> None:
        self._log("set_gains", gains)
        self.gains = gains
        self.controller.set_gains(gains)

    def set_tracker(self, name: str) -> None:
        self._log("set_tracker", name)
        self.tracker = name

    def set_experiment(self, *, object: str, disturbance: str) -> None:
        self._log("set_experiment", object, disturbance)
        self.object, self.disturbance = object, disturbance

    def mark(self, text: str, **detail: Any) -> None:
        self._log("mark", text, *([detail] if detail else []))
        if self.gate is not None:
            self.gate.wait(10)

    def restart_disturbance(self) -> None:
        self._log("restart_disturbance")

    def truth_box(self) -> Box | None:
        return target_box(self.seq) if self.config.vehicle == "sim" else None

    # -- test controls --------------------------------------------------------------------
    def advance(self, n: int = 1) -> None:
        """n new frames; while locked the box follows the target and the PI answers."""
        for _ in range(n):
            frame = make_frame(self.seq + 1)
            self._latest = (self.seq + 1, frame)
            self.seq += 1
            if self.state == "locked" and self.ref_box is not None:
                self.box = target_box(self.seq)
                self.deviation = compute_deviation(self.ref_box, self.box, 0.25, 0.25)
                self.command = self.controller.update(self.deviation, 1 / 30).command
                self.rec_frames += 1

    def _next_name(self) -> str | None:
        try:
            return next_free_path(
                Path(self.config.out_dir), self.disturbance, self.object, self.tracker
            ).name
        except Exception:  # noqa: BLE001 - like the engine: no folder, no name
            return None

    def _finish(self) -> None:
        if self.recording:
            self.finished.append(self.recording)
        self.recording = None
        self.ref_box = self.box = self.deviation = None
        self.rec_frames = 0


__all__ = ["FakeConfig", "FakeEngine", "make_frame", "replace", "target_box"]
