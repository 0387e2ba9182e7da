"""The simulator's truth is asked for off the video thread and out of the core lock: a
simulator that answers after 2 s delays no frame, no lock and no stop (issue 25).

The real engine and the real simulator (its own process, UDP on 127.0.0.1); only the
truth RPC is slowed, as a loaded or dying simulator would answer it."""

from __future__ import annotations

import json
import threading
import time
from pathlib import Path

import pytest

from lockctl.engine import Engine, EngineConfig
from lockctl.engine.simbridge import SimBridge
from lockctl.engine.truth import TruthTarget, TruthWorker
from lockctl.errors import LockctlError
from recorder.read.reader import open_recording
from recorder.records import EventRecord, FrameRecord, TruthRecord
from tests.support.wait import wait_until

SLOW_S = 2.0


def test_a_slow_truth_never_blocks_the_caller_and_a_drain_is_bounded() -> None:
    release = threading.Event()
    answered: list[int] = []

    def truth(vf):  # the simulator answering after a long while
        release.wait(SLOW_S)
        answered.append(vf)
        return vf

    worker = TruthWorker(truth, maxsize=4)
    got: list[object] = []
    target = TruthTarget(got.append)
    t0 = time.monotonic()
    for n in range(10):
        worker.put(target, n)  # type: ignore[arg-type]
    put_s = time.monotonic() - t0
    t1 = time.monotonic()
    worker.drain(target, timeout_s=0.2)
    drain_s = time.monotonic() - t1
    release.set()
    worker.close()
    assert put_s < 0.5 * SLOW_S  # ten frames handed in while the first truth takes 2 s
    assert drain_s < 0.5 * SLOW_S
    # the queue held 4 (+1 being asked): the rest, and what the drain gave up on, are missing
    assert target.missing == 10 and got == []
    assert target.closed


def test_a_dead_simulator_costs_the_truth_of_a_frame_only() -> None:
    def truth(vf):
        if vf % 2:
            raise LockctlError("the simulator is not running", status=1)
        return vf

    worker = TruthWorker(truth)
    got: list[object] = []
    target = TruthTarget(got.append)
    for n in range(6):
        worker.put(target, n)  # type: ignore[arg-type]
    worker.drain(target, timeout_s=5.0)
    worker.close()
    assert got == [0, 2, 4] and target.missing == 3


@pytest.fixture
def slow_truth(monkeypatch):
    real = SimBridge.truth_record
    calls = {"n": 0}

    def slow(self, vf):
        calls["n"] += 1
        time.sleep(SLOW_S)
        return real(self, vf)

    monkeypatch.setattr(SimBridge, "truth_record", slow)
    return calls


def test_a_simulator_answering_after_2s_delays_no_frame_lock_or_stop(
    tmp_path: Path, slow_truth
) -> None:
    eng = Engine(EngineConfig(vehicle="sim", out_dir=tmp_path, tracker="mosse", disturbance="no"))
    eng.start(link_timeout_s=10)
    try:
        wait_until(lambda: eng.latest_frame() is not None, 15, "a decoded frame")
        wait_until(lambda: eng.truth_box() is not None, 10, "the simulator's true box")
        box = eng.truth_box()
        assert box is not None
        t0 = time.monotonic()
        eng.start_lock(box)
        lock_s = time.monotonic() - t0
        wait_until(lambda: eng.snapshot().rec_frames >= 45, 20, "1.5 s of frames recorded")
        t1 = time.monotonic()
        eng.stop_lock()
        stop_s = time.monotonic() - t1
    finally:
        eng.close()
    (path,) = tmp_path.glob("*.mcap")
    assert slow_truth["n"] >= 1  # the worker was asking, two seconds an answer
    assert lock_s < SLOW_S and stop_s < SLOW_S, (lock_s, stop_s)
    with open_recording(path) as rec:
        records = list(rec.records())
    frames = [r for r in records if isinstance(r, FrameRecord)]
    truths = [r for r in records if isinstance(r, TruthRecord)]
    missing = [
        json.loads(r.detail)
        for r in records
        if isinstance(r, EventRecord) and r.kind == "truth_missing"
    ]
    # every frame is recorded; the truths the simulator could not give in time are said
    assert len(frames) >= 45 and len(truths) < len(frames)
    assert missing and missing[0]["frames"] == len(frames) - len(truths)
