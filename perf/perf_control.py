"""The locking math and the closed-loop bench loop: what they cost beside a tracker.

- ``core_us``: per call of ``compute_deviation``, ``FailureDetector.check``,
  ``Controller.update``, ``LockCore.step`` with the ``truth`` oracle (the pure step
  without tracker work) and the engine's attitude pick for a frame (a full window of 200
  ATTITUDE messages at 50 Hz, the frame 70 ms old), in microseconds, and each over MOSSE's
  update (the cheapest tracker, measured in the same process on 640x480 simulator frames);
- ``closedloop``: one ``rovlock bench`` run (replay.bench.closed_loop, truth tracker, the
  structure, no disturbance, ``SECONDS`` of virtual time, recording on): virtual seconds
  per wall second, and the share of the wall time spent rendering the simulator frames.

    .venv/bin/python perf/run.py --only control
"""

from __future__ import annotations

import statistics
import tempfile
import time
from typing import Any

SECONDS = 4.0
N = 2000


def _us(fn: Any, n: int = N) -> float:
    times = []
    for _ in range(n):
        t0 = time.perf_counter_ns()
        fn()
        times.append(time.perf_counter_ns() - t0)
    return statistics.median(times) / 1e3


def run() -> dict:
    import cv2

    from lockctl.core.control import DEFAULT_GAINS, Controller
    from lockctl.core.deviation import compute_deviation
    from lockctl.core.failure import FailureDetector
    from lockctl.core.lock_core import CoreFrame, LockCore
    from lockctl.engine.plumbing import Attitudes
    from lockctl.geometry import Box
    from lockctl.sim.config import SimConfig
    from lockctl.sim.lockstep import Lockstep
    from lockctl.trackers.factory import create_tracker
    from lockctl.video.frames import VideoFrame, decode_jpeg, encode_jpeg
    from recorder.records import ImuRecord
    from replay.bench.closed_loop import RunSpec, run_closed_loop

    ref, cur = Box(260.0, 180.0, 120.0, 120.0), Box(263.5, 178.0, 118.0, 121.0)
    det = FailureDetector(640, 480)
    det.reset(ref)
    ctl = Controller(DEFAULT_GAINS)
    dev = compute_deviation(ref, cur, 0.1, 0.05)
    atts = Attitudes()
    for i in range(400):
        atts.add(ImuRecord(i * 20_000_000, 0.0, 0.0, 0.1, 0.0, 0.0, 0.0))
    late = VideoFrame(0, 399 * 20_000_000 - 70_000_000, "h264", b"", None, 640, 480, True, 0)

    sim = Lockstep(SimConfig(object="s", disturbance="no", seed=0))
    sim.advance(500_000_000)
    frames = [decode_jpeg(encode_jpeg(sim.render()))]
    for _ in range(60):
        sim.advance(33_333_333)
        frames.append(decode_jpeg(encode_jpeg(sim.render())))
    box = sim.truth().box
    threads = cv2.getNumThreads()
    cv2.setNumThreads(1)
    try:
        mosse = create_tracker("mosse")
        mosse.init(frames[0], box)
        it = iter(frames[1:] * 40)
        mosse_us = _us(lambda: mosse.update(next(it)), 1200)
        core = LockCore(tracker="truth", gains=DEFAULT_GAINS, truth=lambda: box)
        core.lock(CoreFrame(0, 0, frames[0]), box, None, 0)
        seq = iter(range(1, 10**9))

        def step() -> None:
            k = next(seq)
            core.step(CoreFrame(k, k * 33_333_333, frames[k % 60]), None, k * 33_333_333)

        figures = {
            "compute_deviation": _us(lambda: compute_deviation(ref, cur, 0.1, 0.05)),
            "failure_check": _us(lambda: det.check(True, cur)),
            "controller_update": _us(lambda: ctl.update(dev, 1 / 30)),
            "lockcore_step_truth": _us(step),
            "attitude_pick": _us(lambda: atts.for_frame(late)),
        }
    finally:
        cv2.setNumThreads(threads)
    core_us = {k: round(v, 2) for k, v in figures.items()}
    ratios = {k: round(v / mosse_us, 3) for k, v in figures.items()}

    # the whole bench loop, and how much of it is the simulator's renderer
    sim2 = Lockstep(SimConfig(object="s", disturbance="no", seed=0))
    t0 = time.perf_counter()
    for _ in range(30):
        sim2.render()
    render_ms = (time.perf_counter() - t0) / 30 * 1e3
    with tempfile.TemporaryDirectory() as tmp:
        spec = RunSpec(
            tracker="truth",
            object="s",
            disturbance="no",
            seed=0,
            out_dir=tmp,
            duration_s=SECONDS,
            cost_ms=0.0,
        )
        t0 = time.perf_counter()
        out = run_closed_loop(spec)
        wall = time.perf_counter() - t0
    frames_n = round(SECONDS * 30)
    return {
        "baseline": "mosse update on 640x480 simulator frames",
        "mosse_update_us": round(mosse_us, 1),
        "core_us": core_us,
        "x_mosse": ratios,
        "closedloop": {
            "virtual_s": SECONDS,
            "wall_s": round(wall, 2),
            "virtual_per_wall": round(SECONDS / wall, 2),
            "render_ms_per_frame": round(render_ms, 2),
            "render_share": round(render_ms * frames_n / 1e3 / wall, 2),
            "processed": out.row["processed"],
        },
    }


if __name__ == "__main__":
    import json

    print(json.dumps(run(), indent=2))
