"""``rovlock lock``'s summary: per-processed-frame figures and the result dictionary.

:meth:`LockSummary.on_step` runs on the engine's control thread after every processed
frame, so it must never wait: the next frame is stepped only when it returns, and the
fps and latency the summary reports would include the wait.  With the simulator the
ground truth of a frame is one socket-pair RPC to the simulator's process (up to 5 s
when it is slow), so the step only hands the frame to a truth thread
(``rovlock-summary-truth``), which asks the simulator for the truth of that very
picture (by its RTP timestamp; the simulator keeps the last frames' truths) and does
the arithmetic.  :meth:`LockSummary.finish` ends that thread after the engine closed.
"""

from __future__ import annotations

import math
import queue
import signal
import statistics
import threading
from typing import TYPE_CHECKING, Any

from lockctl.core.deviation import wrap_pi
from lockctl.core.lock_state import LockState
from lockctl.engine.simbridge import SimBridge, truth_pose
from lockctl.errors import LockctlError
from lockctl.link import preflight

if TYPE_CHECKING:
    from lockctl.core.lock_core import StepOutput
    from lockctl.engine import Engine
    from lockctl.video.frames import VideoFrame

Pose = tuple[float, float, float, float, float, float]


class LockSummary:
    """Per-processed-frame figures, fed from the control thread without blocking it.

    With the simulator, :meth:`measure_truth` (at the lock) adds the vehicle's true
    distance and yaw from its pose at the lock, per processed frame.
    """

    def __init__(self) -> None:
        self.pos_px: list[float] = []
        self.yaw: list[float] = []
        self.truth_m: list[float] = []
        self.truth_yaw: list[float] = []
        self.truth_missed = 0  # frames whose truth could not be had (the simulator ended)
        self.processed = 0
        self.fail = ""
        self._bridge: SimBridge | None = None
        self._ref: Pose = (0.0,) * 6
        self._frames: queue.SimpleQueue[VideoFrame | None] = queue.SimpleQueue()
        self._thread: threading.Thread | None = None

    def measure_truth(self, bridge: SimBridge, ref_pose: Pose) -> None:
        """From now on, the truth of every processed frame against ``ref_pose`` (the true
        pose at the lock), fetched on the truth thread (started here)."""
        if self._thread is not None:
            return
        self._bridge, self._ref = bridge, ref_pose
        self._thread = threading.Thread(
            target=self._truth_loop, name="rovlock-summary-truth", daemon=True
        )
        self._thread.start()

    def on_step(self, vf: VideoFrame, out: StepOutput) -> None:
        """The control thread's callback: counts and arithmetic only, never an RPC."""
        self.processed += 1
        if out.failure and not self.fail:
            self.fail = out.failure
        if out.deviation is not None and out.state == LockState.LOCKED:
            self.pos_px.append(math.hypot(out.deviation.dx, out.deviation.dy))
            self.yaw.append(abs(out.deviation.dyaw))
        if self._thread is not None:
            self._frames.put(vf)  # SimpleQueue.put never blocks

    def _truth_loop(self) -> None:
        bridge, ref = self._bridge, self._ref
        assert bridge is not None
        while (vf := self._frames.get()) is not None:
            try:
                x, y, z, _, _, yaw = truth_pose(bridge.frame_truth(vf))
            except LockctlError:
                self.truth_missed += 1  # the simulator stopped with frames still queued
                continue
            self.truth_m.append(math.dist((x, y, z), ref[:3]))
            self.truth_yaw.append(abs(wrap_pi(yaw - ref[5])))

    def finish(self, timeout_s: float = 10.0) -> None:
        """End the truth thread once the frames queued so far are done (call it after the
        engine closed, so no step adds more)."""
        if self._thread is not None and self._thread.is_alive():
            self._frames.put(None)
            # bounded: each truth call gives up after 5 s, or at once once the sim stopped
            self._thread.join(timeout_s)


def median(values: list[float]) -> float | None:
    return float(statistics.median(values)) if values else None


def p99_ms(values: list[int]) -> float | None:
    if not values:
        return None
    v = sorted(values)
    return round(v[min(len(v) - 1, int(0.99 * len(v)))] / 1e6, 3)


def result(engine: Engine, s: LockSummary, sim: bool, caught: list[int]) -> dict[str, Any]:
    """The summary ``rovlock lock`` prints (``--json``: as one object)."""
    rec = engine.recording
    ws = rec.stats if rec is not None else None
    kept = rec.on_disk if rec is not None else None
    dur = ws.duration_s if ws else 0.0
    res: dict[str, Any] = {
        # what is really on disk: the finished file, the .part a writer error left, or None
        "file": str(kept) if kept else None,
        "frames": ws.frames if ws else 0,
        "processed": s.processed,
        "fps": round(s.processed / dur, 2) if dur > 0 else 0.0,
        "fail": bool(s.fail),
        "fail_reason": s.fail or None,
        "median_position_error_px": median(s.pos_px),
        "median_yaw_error_rad": median(s.yaw),
        "drops": ws.drops if ws else 0,
        "latency_p99_ms": p99_ms(engine.latencies_ns),
        "stopped_by": signal.Signals(caught[0]).name if caught else None,
        "video": engine.video_counters() or None,  # RTP receive counters (docs/engine.md)
    }
    res["preflight"] = preflight.to_json(preflight.checks_of(engine.preflight))
    if rec is not None and rec.final is None:
        res["recording_error"] = str(rec.error)
    if sim:
        res["truth_median_position_error_m"] = median(s.truth_m)
        res["truth_median_yaw_error_rad"] = median(s.truth_yaw)
    return res
