"""Recorder benchmark: submit() latency on the caller's thread, and the writer's sustained rate.

Usage: python perf/perf_recorder.py   (or python perf/run.py --only recorder)

1. ``live``: a 1080p JPEG camera at 30 fps for ``LIVE_S`` seconds, each frame with the
   records of a locked session (image, IMU, track, deviation, command, MAVLink, truth),
   paced in real time as the control loop would.  Reported: the time to hand one frame's
   records to the writer (p50, p99, max; target p99 <= 0.2 ms), beside a baseline measured
   in the same process: putting the same records on a bare ``queue.SimpleQueue``.  Drops
   must be 0.
2. ``sustained``: the same stream submitted as fast as possible (the queue holds it all);
   frames written per second until ``finish()`` returned, as a multiple of real time
   (target >= 10x), beside a baseline: writing the same JPEG bytes with plain ``f.write``
   (the ratio is what to compare when the disk or the CPU is shared), and per CPU second
   of the process (the writer thread's work, one core).
3. ``read_finished``: a finished recording (600 frames x 7 topics, 1 MB chunks) read back
   in log-time order by ``Recording.raw()``, against mcap's log-time merge of the chunk
   indexes that it replaced (same file, same process, same order checked):
   ``python perf/perf_recorder.py --read`` runs only this part.
"""

from __future__ import annotations

import queue
import statistics
import sys
import tempfile
import time
from pathlib import Path

import cv2
import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent / "tests" / "recorder"))

from writer_fixtures import frame_records, sample_metadata  # noqa: E402

from recorder.writer import SessionWriter  # noqa: E402

WIDTH, HEIGHT, FPS = 1920, 1080, 30
LIVE_S = 6.0
SUSTAINED_FRAMES = 300  # 10 s of video


def make_frames(n: int = 30) -> list[bytes]:
    """1080p JPEGs (q90) of a textured scene that moves, ~ the size a camera gives."""
    rng = np.random.default_rng(0)
    base = cv2.resize(rng.integers(0, 255, (68, 120, 3), dtype=np.uint8), (WIDTH, HEIGHT))
    base = cv2.GaussianBlur(base, (0, 0), 3)
    noise = rng.integers(0, 24, (HEIGHT, WIDTH, 3), dtype=np.uint8)
    out = []
    for i in range(n):
        img = np.roll(base, i * 7, axis=1) + noise
        cv2.rectangle(img, (800 + 4 * i, 400), (1000 + 4 * i, 600), (40, 200, 255), -1)
        ok, buf = cv2.imencode(".jpg", img, [cv2.IMWRITE_JPEG_QUALITY, 90])
        assert ok
        out.append(buf.tobytes())
    return out


def _records(seq: int, stamp: int, jpeg: bytes) -> list:
    return frame_records(seq, stamp, jpeg, WIDTH, HEIGHT)


def _pct(values: list[float], q: float) -> float:
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, int(round(q * (len(ordered) - 1))))]


def bench_live(folder: Path, jpegs: list[bytes]) -> dict:
    path = folder / "no-disturb-s-csrt.mcap"
    writer = SessionWriter(path, metadata=sample_metadata(path.name)).open()
    n = int(LIVE_S * FPS)
    submit_ms: list[float] = []
    base_ms: list[float] = []
    bare: queue.SimpleQueue = queue.SimpleQueue()
    start = time.monotonic()
    for seq in range(n):
        recs = _records(seq, time.time_ns(), jpegs[seq % len(jpegs)])
        t0 = time.perf_counter_ns()
        for r in recs:
            writer.submit(r)
        t1 = time.perf_counter_ns()
        for r in recs:  # the baseline: the bare queue hand-off of the same records
            bare.put((t1, r))
        t2 = time.perf_counter_ns()
        submit_ms.append((t1 - t0) / 1e6)
        base_ms.append((t2 - t1) / 1e6)
        time.sleep(max(0.0, start + (seq + 1) / FPS - time.monotonic()))
    out = writer.finish()
    stats = writer.stats
    p99, b99 = _pct(submit_ms, 0.99), _pct(base_ms, 0.99)
    return {
        "frames": n,
        "records_per_frame": len(recs),
        "jpeg_kb_mean": round(statistics.fmean(len(j) for j in jpegs) / 1024, 1),
        "submit_ms_p50": round(_pct(submit_ms, 0.5), 4),
        "submit_ms_p99": round(p99, 4),
        "submit_ms_max": round(max(submit_ms), 4),
        "baseline_queue_ms_p50": round(_pct(base_ms, 0.5), 4),
        "baseline_queue_ms_p99": round(b99, 4),
        "submit_vs_baseline_p99": round(p99 / b99, 2) if b99 else None,
        "target_p99_ms": 0.2,
        "meets_target": p99 <= 0.2,
        "drops": stats.drops,
        "file_mb": round(out.stat().st_size / 1e6, 1),
    }


def bench_sustained(folder: Path, jpegs: list[bytes]) -> dict:
    path = folder / "no-disturb-s-csrt-r2.mcap"
    writer = SessionWriter(
        path, metadata=sample_metadata(path.name), queue_size=1 << 16, queue_bytes=1 << 31
    ).open()
    batches = [_records(s, s * 33_333_333, jpegs[s % len(jpegs)]) for s in range(SUSTAINED_FRAMES)]
    t0 = time.perf_counter()
    cpu0 = time.process_time()
    for recs in batches:
        for r in recs:
            writer.submit(r)
    submitted_s = time.perf_counter() - t0
    out = writer.finish()
    elapsed = time.perf_counter() - t0
    cpu = time.process_time() - cpu0  # ~ the writer thread's: the submits take ~2 % of it
    fps = SUSTAINED_FRAMES / elapsed
    size = out.stat().st_size
    # baseline: the same JPEG bytes written with plain file writes (and an fsync at the end)
    raw = folder / "raw.bin"
    t0 = time.perf_counter()
    with open(raw, "wb") as f:
        for s in range(SUSTAINED_FRAMES):
            f.write(jpegs[s % len(jpegs)])
        f.flush()
        import os

        os.fsync(f.fileno())
    raw_s = time.perf_counter() - t0
    raw_fps = SUSTAINED_FRAMES / raw_s
    return {
        "frames": SUSTAINED_FRAMES,
        "seconds": round(elapsed, 3),
        "submit_seconds": round(submitted_s, 3),
        "frames_per_s": round(fps, 1),
        "x_real_time": round(fps / FPS, 1),
        "target_x_real_time": 10,
        "meets_target": fps / FPS >= 10,
        "cpu_seconds": round(cpu, 3),
        "x_real_time_per_cpu_core": round(SUSTAINED_FRAMES / cpu / FPS, 1),
        "mb_per_s": round(size / elapsed / 1e6, 1),
        "drops": writer.stats.drops,
        "baseline_raw_write_frames_per_s": round(raw_fps, 1),
        "writer_vs_raw_write": round(fps / raw_fps, 3),
    }


READ_FRAMES = 600  # 20 s at 30 fps, 7 topics a frame
READ_REPEATS = 5


def _read_recording(folder: Path) -> Path:
    """A finished recording of several chunks: 640x480 JPEGs and the lock topics."""
    from writer_fixtures import make_jpeg

    path = folder / "no-disturb-s-csrt-r3.mcap"
    jpegs = [make_jpeg(i, 640, 480) for i in range(30)]
    clock = iter(range(10**18, 10**18 + 10**15, 1000)).__next__
    with SessionWriter(
        path,
        metadata=sample_metadata(path.name),
        clock=clock,
        queue_size=1 << 20,
        queue_bytes=1 << 31,
        chunk_bytes=1 << 20,
    ) as writer:
        for seq in range(READ_FRAMES):
            for r in frame_records(seq, seq * 33_333_333, jpegs[seq % 30], 640, 480):
                writer.submit(r)
    return path


def bench_read(folder: Path) -> dict:
    """Reading a finished file in log-time order: ``Recording.raw()`` (file order, the
    chunks parsed directly) against the baseline it replaced, mcap's
    ``SeekingReader.iter_messages(log_time_order=True)`` (a merge of the chunk indexes),
    the same file in the same process, alternating, best of ``READ_REPEATS``."""
    from mcap.reader import SeekingReader

    from recorder.read.reader import open_recording

    path = _read_recording(folder)

    def old() -> list[tuple[int, str, int]]:
        with open(path, "rb") as fh:
            it = SeekingReader(fh).iter_messages(log_time_order=True)
            return [(m.log_time, c.topic, m.sequence) for _s, c, m in it]

    def new() -> list[tuple[int, str, int]]:
        with open_recording(path) as rec:
            return [(m.log_time, m.topic, m.sequence) for m in rec.raw()]

    def records() -> int:
        with open_recording(path) as rec:
            return sum(1 for _ in rec.records())

    times: dict[str, list[float]] = {"old": [], "new": [], "records": []}
    outs = {}
    for _ in range(READ_REPEATS):
        for name, fn in (("old", old), ("new", new), ("records", records)):
            t0 = time.perf_counter()
            outs[name] = fn()
            times[name].append(time.perf_counter() - t0)
    if outs["new"] != outs["old"]:
        msg = "Recording.raw() is not in the order of mcap's log-time merge"
        raise RuntimeError(msg)
    with open_recording(path) as rec:
        chunks = len(rec._seeking.get_summary().chunk_indexes)  # type: ignore[union-attr]
    n = len(outs["old"])
    best = {k: min(v) for k, v in times.items()}
    return {
        "messages": n,
        "chunks": chunks,
        "file_mb": round(path.stat().st_size / 1e6, 1),
        "baseline_mcap_log_time_order_msgs_per_s": round(n / best["old"]),
        "baseline_us_per_message": round(best["old"] / n * 1e6, 1),
        "raw_msgs_per_s": round(n / best["new"]),
        "raw_us_per_message": round(best["new"] / n * 1e6, 1),
        "raw_vs_baseline_speed": round(best["old"] / best["new"], 2),
        "records_msgs_per_s": round(outs["records"] / best["records"]),
        "same_order": True,
    }


def run(only_read: bool = False) -> dict:
    with tempfile.TemporaryDirectory(prefix="rovlock-perf-") as tmp:
        folder = Path(tmp)
        read = bench_read(folder)
        if only_read:
            return {"read_finished": read}
        jpegs = make_frames()
        live = bench_live(folder, jpegs)
        sustained = bench_sustained(folder, jpegs)
    return {"live_1080p30": live, "sustained_1080p": sustained, "read_finished": read}


if __name__ == "__main__":
    import json

    print(json.dumps(run(only_read="--read" in sys.argv), indent=2))
