"""``rovlock lock``'s summary never waits for the simulator on the control thread.

Review defect 6: the step callback runs on the engine's control thread, and the truth of a
frame is a blocking RPC to the simulator's process.  Here the simulator's truth calls
block until the test lets them go, and fail outright on the thread that steps: the
callback must return at once with the calls still pending, and the figures come out the
same once the truth arrives.
"""

from __future__ import annotations

import math
import threading

import pytest

from lockctl.cli.lock_summary import LockSummary, result
from lockctl.core.control import NEUTRAL
from lockctl.core.deviation import Deviation
from lockctl.core.lock_core import StepOutput
from lockctl.engine.simbridge import SimBridge
from lockctl.errors import LockctlError
from lockctl.sim.world import Truth
from lockctl.video.frames import VideoFrame


class BlockingSim:
    """A SimProcess whose truth calls wait for ``release`` (as a slow simulator's RPC)."""

    def __init__(self, forbidden: int) -> None:
        self.forbidden = forbidden  # the stepping thread: no call may come from it
        self.release = threading.Event()
        self.asked: list[int] = []
        self.stopped = False

    def _answer(self, rtp_ts: int) -> Truth:
        if threading.get_ident() == self.forbidden:
            msg = "truth asked on the control thread"
            raise AssertionError(msg)
        self.asked.append(rtp_ts)
        # generous: only a hung test would reach it (then the figures below are missing)
        assert self.release.wait(30.0)
        if self.stopped:
            msg = "the simulator is not running"
            raise LockctlError(msg, status=1)
        return Truth(0, 0.1 * rtp_ts, 0.0, 0.0, 0.0, 0.0, 0.01 * rtp_ts, None, True, "")

    def frame_truth(self, rtp_ts: int) -> Truth | None:
        return self._answer(rtp_ts)

    def truth(self) -> Truth:
        return self._answer(0)


def frame(seq: int) -> VideoFrame:
    return VideoFrame(seq, seq, "h264", b"", None, 4, 4, seq == 0, seq, rtp_ts=seq)


def locked(dx: float) -> StepOutput:
    dev = Deviation(dx, 0.0, 0.0, -0.5)
    return StepOutput("locked", NEUTRAL, 0, None, None, dev, "", 0, (), ())


def test_the_step_callback_returns_while_the_truth_is_still_pending() -> None:
    sim = BlockingSim(forbidden=threading.get_ident())
    summary = LockSummary()
    summary.measure_truth(SimBridge(sim), (0.0,) * 6)  # type: ignore[arg-type]
    for seq in range(1, 4):
        summary.on_step(frame(seq), locked(3.0 * seq))  # would raise if it asked the sim
    # all three steps are done while the truth thread still waits on the first answer
    assert summary.processed == 3 and summary.pos_px == [3.0, 6.0, 9.0]
    assert summary.truth_m == [] and summary.yaw == [0.5] * 3
    sim.release.set()
    summary.finish()
    assert sim.asked == [1, 2, 3]  # the truth of each processed picture, by RTP timestamp
    assert summary.truth_m == [math.dist((0.1 * s, 0, 0), (0, 0, 0)) for s in (1, 2, 3)]
    assert summary.truth_yaw == pytest.approx([0.01 * s for s in (1, 2, 3)])


def test_frames_still_queued_when_the_simulator_stops_are_left_out() -> None:
    sim = BlockingSim(forbidden=threading.get_ident())
    summary = LockSummary()
    summary.measure_truth(SimBridge(sim), (0.0,) * 6)  # type: ignore[arg-type]
    summary.on_step(frame(1), locked(1.0))
    summary.on_step(frame(2), locked(1.0))
    sim.stopped = True  # the engine closed and stopped the simulator
    sim.release.set()
    summary.finish()
    assert summary.truth_m == [] and summary.truth_missed == 2


def test_without_the_simulator_there_is_no_truth_thread_and_no_truth_figures() -> None:
    class Engine:
        recording = None
        latencies_ns = [1_000_000, 2_000_000]
        preflight = None

        def video_counters(self) -> dict[str, int]:
            return {}

    summary = LockSummary()
    summary.on_step(frame(1), locked(4.0))
    summary.finish()
    res = result(Engine(), summary, sim=False, caught=[])
    assert res["processed"] == 1 and res["median_position_error_px"] == 4.0
    assert "truth_median_position_error_m" not in res
    assert res["latency_p99_ms"] == 2.0
