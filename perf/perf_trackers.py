"""Per-tracker update time and frame rate at 640x480, with ratios to MOSSE.

A 120 px textured square moves on a Lissajous path (<= 4 px a frame) over a
textured background with camera noise; each tracker is initialised on the true
box and updated on ``N_FRAMES`` frames (the first ``WARMUP`` not timed).  The
figures are medians and 90th percentiles of ``time.perf_counter_ns`` around
``Tracker.update`` (the lockctl wrapper, i.e. what the engine pays), and
``fps = 1000 / median_ms``.  MOSSE, the cheapest, is measured in the same
process as the baseline: compare ratios across machines, not milliseconds.

    .venv/bin/python perf/run.py --only trackers
"""

from __future__ import annotations

import math
import statistics
import time

import cv2
import numpy as np

WIDTH, HEIGHT, SIZE = 640, 480, 120
N_FRAMES, WARMUP = 80, 5


def _frames(n: int, seed: int = 11) -> tuple[list[np.ndarray], list[tuple[float, ...]]]:
    rng = np.random.default_rng(seed)
    bg = cv2.GaussianBlur(rng.integers(0, 256, (HEIGHT, WIDTH, 3), dtype=np.uint8), (0, 0), 6)
    bg = cv2.normalize(bg, None, 40, 110, cv2.NORM_MINMAX).astype(np.uint8)
    tex = cv2.GaussianBlur(rng.integers(0, 256, (SIZE, SIZE, 3), dtype=np.uint8), (0, 0), 2)
    tex = cv2.normalize(tex, None, 0, 255, cv2.NORM_MINMAX).astype(np.uint8)
    frames, boxes = [], []
    for i in range(n):
        t = 2 * math.pi * i / 120
        x = int(round(WIDTH / 2 + 60 * math.sin(t) - SIZE / 2))
        y = int(round(HEIGHT / 2 + 36 * math.sin(2 * t) - SIZE / 2))
        f = bg.copy()
        f[y : y + SIZE, x : x + SIZE] = tex
        noise = np.random.default_rng((seed, i)).normal(0, 6, f.shape)
        frames.append(np.clip(f + noise, 0, 255).astype(np.uint8))
        boxes.append((float(x), float(y), float(SIZE), float(SIZE)))
    return frames, boxes


def measure(name: str, frames: list[np.ndarray], box0: tuple[float, ...]) -> dict[str, float]:
    from lockctl.geometry import Box
    from lockctl.trackers.factory import create_tracker

    tracker = create_tracker(name)
    tracker.init(frames[0], Box(*box0))
    times, oks = [], 0
    for i, frame in enumerate(frames[1:]):
        t0 = time.perf_counter_ns()
        ok, _ = tracker.update(frame)
        dt = time.perf_counter_ns() - t0
        oks += ok
        if i >= WARMUP:
            times.append(dt / 1e6)
    times.sort()
    median = statistics.median(times)
    return {
        "median_ms": round(median, 3),
        "p90_ms": round(times[int(0.9 * (len(times) - 1))], 3),
        "fps": round(1000.0 / median, 1),
        "ok_frames": oks,
    }


def run() -> dict:
    from lockctl.trackers.opencv import TRACKER_NAMES

    frames, boxes = _frames(N_FRAMES)
    per = {name: measure(name, frames, boxes[0]) for name in TRACKER_NAMES}
    base = per["mosse"]["median_ms"]
    for fig in per.values():
        fig["x_mosse"] = round(fig["median_ms"] / base, 1)
    return {
        "frame": f"{WIDTH}x{HEIGHT}",
        "target_px": SIZE,
        "frames": N_FRAMES - 1 - WARMUP,
        "opencv": cv2.__version__,
        "cv2_threads": cv2.getNumThreads(),
        "baseline": "mosse",
        "trackers": per,
    }


if __name__ == "__main__":
    import json

    print(json.dumps(run(), indent=2))
