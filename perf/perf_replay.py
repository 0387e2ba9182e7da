"""Replay overhead and scaling (issue 7).

1. Overhead: frames/s of ``replay.runner.run_job`` (reading the MCAP file, decoding,
   the tracker, failure judging and the per-frame table and summary) against a bare
   loop of ``decode_jpeg`` + ``resize_for_tracker`` + ``Tracker.update`` on the same
   frames already in memory, with MOSSE at 640x480 (a ~128x104 px target), every frame
   processed.  ``replay_ratio`` = replay fps / bare fps; ``overhead`` = 1 - ratio
   (target: at most 0.15).  Best of ``repeats``, interleaved, in this process.  Measured
   reading in line (as pool and Dask workers do) and, as ``read_ahead_*``, reading and
   decoding ahead in a thread (replay.prefetch; what an in-process ``--jobs 1`` does).
   ``cpu_ratio``: the same with CPU time (all threads) instead of wall time, which does
   not count waiting for a core while other work loads the machine.
   ``overhead_from_parts``: the sum of what replay adds, each part timed alone (reading the
   small topics, the camera messages, the per-frame table), over the bare loop's time.
2. Scaling: the same ``jobs`` replay jobs on a process pool of 1 then 2 workers
   (spawned and warmed first, so the figure is throughput, not start-up); ``speedup``
   = time(1) / time(2) (target: at least 1.7 on 2 cores).  ``speedup_cold`` includes
   starting the pool, as ``rovlock replay --jobs 2`` pays it once per command.

Run: ``.venv/bin/python perf/perf_replay.py`` (or through perf/run.py).
"""

from __future__ import annotations

import json
import math
import sys
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests" / "replay"))


def _bare_loop(path: Path, tracker: str) -> tuple[int, float, float]:
    """(frames, seconds, CPU seconds) of decode + resize + update on frames read before."""
    from lockctl.core.tracking import resize_for_tracker
    from lockctl.trackers.factory import create_tracker
    from lockctl.video.frames import decode_jpeg
    from recorder.read.reader import open_recording
    from replay.source import load_session

    log = load_session(path)
    seg = log.segments[0]
    with open_recording(path) as rec:
        frames = [r for r in rec.records([log.camera_topic])]
    init = next(f for f in frames if f.seq == seg.start_seq)
    todo = [f for f in frames if seg.contains(f.seq, f.stamp_ns)]
    trk = create_tracker(tracker, seed=seg.seed)
    trk.init(resize_for_tracker(decode_jpeg(init.data), seg.working_size), seg.roi)
    t0, c0 = time.perf_counter(), time.process_time()
    for f in todo:
        trk.update(resize_for_tracker(decode_jpeg(f.data), seg.working_size))
    return len(todo), time.perf_counter() - t0, time.process_time() - c0


def _replay(path: Path, tracker: str, read_ahead: int) -> tuple[int, float, dict[str, Any], float]:
    from replay.runner import Job, run_job
    from replay.source import _cached

    _cached.cache_clear()  # a cold run: the recording's small topics are read again
    t0, c0 = time.perf_counter(), time.process_time()
    res = run_job(Job(str(path), tracker, "every"), read_ahead=read_ahead)
    return int(res.row["processed"]), time.perf_counter() - t0, res.row, time.process_time() - c0


def _parts(path: Path, tracker: str, repeats: int) -> dict[str, float]:
    """Best times (ms) of what replay adds, each alone: reading the small topics, the
    camera messages, and building the per-frame table and summary."""
    from replay.runner import Job, Runner
    from replay.source import _cached, iter_frames, load_session

    best = {"load_ms": math.inf, "read_ms": math.inf, "table_ms": math.inf}
    runner = Runner(Job(str(path), tracker, "every"), read_ahead=0)
    res = runner.run()
    for _ in range(repeats):
        _cached.cache_clear()
        t0 = time.perf_counter()
        log = load_session(path)
        t1 = time.perf_counter()
        for _fr in iter_frames(log):
            pass
        t2 = time.perf_counter()
        cols = runner._columns()
        runner._summary(cols, 0.0)
        runner._frame_table(cols)
        t3 = time.perf_counter()
        for key, dt in (("load_ms", t1 - t0), ("read_ms", t2 - t1), ("table_ms", t3 - t2)):
            best[key] = min(best[key], dt * 1e3)
    assert res.row["processed"] > 0
    return {k: round(v, 2) for k, v in best.items()}


def warm_worker(_: object = None) -> int:
    """Import what a job needs and pin OpenCV to one thread (to warm a pool up, so that
    the pool's timing starts with workers ready). A worker unpickles it by name: this
    module must be importable as ``perf_replay`` (perf/ on sys.path, as ``run.py`` and
    ``python perf/perf_replay.py`` both have it)."""
    import cv2

    import replay.runner  # noqa: F401

    cv2.setNumThreads(1)
    return 0


def _pool_time(jobs: list[Any], workers: int) -> tuple[float, float]:
    """(warm seconds, cold seconds incl. starting the pool) for the jobs."""
    import multiprocessing

    from replay.executors import run_safely

    t_cold = time.perf_counter()
    ctx = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(max_workers=workers, mp_context=ctx) as pool:
        list(pool.map(warm_worker, range(workers)))
        t0 = time.perf_counter()
        outs = list(pool.map(run_safely, jobs))
        warm = time.perf_counter() - t0
    cold = time.perf_counter() - t_cold
    bad = [o for o in outs if not hasattr(o, "row")]
    if bad:
        msg = f"replay jobs failed: {bad[0]}"
        raise RuntimeError(msg)
    return warm, cold


def run(frames: int = 240, repeats: int = 5, jobs: int = 6, tracker: str = "mosse") -> dict:
    import cv2
    from make_recording import make_recording

    from replay.runner import READ_AHEAD, Job

    cv2.setNumThreads(1)
    with tempfile.TemporaryDirectory() as tmp:
        path = make_recording(
            Path(tmp), tracker, n=frames, skip_every=0, width=640, height=480, truth=True
        )
        _replay(path, tracker, 0)  # warm caches (imports, page cache)
        bares, reps, aheads = [], [], []
        for _ in range(repeats):  # interleaved, so a change of machine load hits all
            bares.append(_bare_loop(path, tracker))
            reps.append(_replay(path, tracker, 0))
            aheads.append(_replay(path, tracker, READ_AHEAD))
        bare = min(bares, key=lambda r: r[1])
        rep = min(reps, key=lambda r: r[1])
        ahead = min(aheads, key=lambda r: r[1])
        if rep[0] != bare[0] or rep[2]["fail"]:
            msg = f"replay processed {rep[0]} frames, the bare loop {bare[0]} ({rep[2]['note']})"
            raise RuntimeError(msg)
        bare_fps, rep_fps, ahead_fps = bare[0] / bare[1], rep[0] / rep[1], ahead[0] / ahead[1]
        parts = _parts(path, tracker, repeats)
        # CPU time (all threads) does not count waiting for a core: steadier under load
        cpu_ratio = min(b[2] for b in bares) / min(r[3] for r in reps)
        cpu_ahead = min(b[2] for b in bares) / min(r[3] for r in aheads)
        job_list = [Job(str(path), tracker, "every") for _ in range(jobs)]
        ones, twos = [], []
        for _ in range(2):  # interleaved against changes of machine load; best of two
            ones.append(_pool_time(job_list, 1))
            twos.append(_pool_time(job_list, 2))
        one_warm, one_cold = min(w for w, _ in ones), min(c for _, c in ones)
        two_warm, two_cold = min(w for w, _ in twos), min(c for _, c in twos)
    return {
        "tracker": tracker,
        "frame_size": "640x480",
        "frames": bare[0],
        "bare_fps": round(bare_fps, 1),
        "replay_fps": round(rep_fps, 1),
        "replay_ratio": round(rep_fps / bare_fps, 3),
        "overhead": round(1.0 - rep_fps / bare_fps, 3),
        "overhead_target": 0.15,
        "cpu_ratio": round(cpu_ratio, 3),
        "read_ahead_cpu_ratio": round(cpu_ahead, 3),
        **parts,
        # the same overhead from its parts, each timed alone (steadier under load)
        "overhead_from_parts": round(sum(parts.values()) / 1e3 / bare[1], 3),
        "read_ahead_fps": round(ahead_fps, 1),
        "read_ahead_ratio": round(ahead_fps / bare_fps, 3),
        "jobs": jobs,
        "pool1_s": round(one_warm, 3),
        "pool2_s": round(two_warm, 3),
        "speedup": round(one_warm / two_warm, 3),
        "speedup_target": 1.7,
        "speedup_cold": round(one_cold / two_cold, 3),
    }


if __name__ == "__main__":
    print(json.dumps(run(), indent=1))
