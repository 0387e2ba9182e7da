"""Control latency of the live engine: frame available -> MANUAL_CONTROL on the wire.

One Engine against the built-in simulator (its own process, real UDP on 127.0.0.1, H.264
RTP video at 640x480 and 30 fps, recording on), locked on the true target box with each
tracker in turn for ``seconds``.  Per processed frame the engine keeps (monotonic ns):

- total: the decoded frame is ready -> the MANUAL_CONTROL datagram has been sent;
- update: the tracker's own update;
- wait: the time the frame waited for the previous update to finish (a slow tracker);
- added = total - update - wait: what the engine itself adds (target: p99 < 3 ms).

MOSSE is the baseline (the cheapest tracker): ``ratio_added_p99`` is each tracker's added
p99 over MOSSE's, measured in the same process.

``start_lock_ms``: how long ``Engine.start_lock`` held the engine (the control loop steps
no frame meanwhile): the process's first lock (``first_start_lock_ms``) and each
tracker's, with the first over the median of the others (``ratio_first_start_lock``).

    python perf/perf_engine.py [--seconds 4] [--trackers mosse,kcf,csrt]
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import tempfile
import time
from pathlib import Path

TRACKERS = ("mosse", "medianflow", "kcf", "tld", "mil", "csrt", "boosting", "truth")


def _pct(values: list[int], q: float) -> float:
    if not values:
        return float("nan")
    v = sorted(values)
    return v[min(len(v) - 1, int(q * len(v)))] / 1e6


def _timed_lock(engine, box) -> float:
    """``engine.start_lock(box)``, and how long it took in ms."""
    t0 = time.perf_counter()
    engine.start_lock(box)
    return (time.perf_counter() - t0) * 1e3


def _recentre(engine, home, seconds: float = 3.0) -> float:
    """Let the oracle steer the vehicle back to where the target was framed at the start
    (a tracker that lost the target leaves the vehicle adrift); the lock's start in ms."""
    engine.set_tracker("truth")
    took = _timed_lock(engine, home)
    t0 = time.monotonic()
    while time.monotonic() - t0 < seconds and engine.state == "locked":
        time.sleep(0.05)
    engine.stop_lock()
    return took


def _lock_for(engine, tracker: str, seconds: float, home) -> dict:
    _recentre(engine, home)
    engine.set_tracker(tracker)
    deadline = time.monotonic() + 10
    while engine.truth_box() is None and time.monotonic() < deadline:
        time.sleep(0.05)
    before = len(engine.timings_ns)
    lock_ms = _timed_lock(engine, engine.truth_box())
    t0 = time.monotonic()
    while time.monotonic() - t0 < seconds and engine.state == "locked":
        time.sleep(0.05)
    elapsed = time.monotonic() - t0
    state = engine.state
    engine.stop_lock()
    rows = engine.timings_ns[before:]
    total, update, wait, added = (list(c) for c in zip(*rows, strict=True)) if rows else ([],) * 4
    return {
        "processed": len(rows),
        "seconds_locked": round(elapsed, 2),
        "processed_fps": round(len(rows) / elapsed, 1),
        "update_ms_median": round(statistics.median(update) / 1e6, 3) if update else None,
        "total_ms_p50": round(_pct(total, 0.5), 3),
        "total_ms_p99": round(_pct(total, 0.99), 3),
        "wait_ms_p50": round(_pct(wait, 0.5), 3),
        "added_ms_p50": round(_pct(added, 0.5), 3),
        "added_ms_p99": round(_pct(added, 0.99), 3),
        "ended_state": state,
        "start_lock_ms": round(lock_ms, 1),
    }


def run(seconds: float = 4.0, trackers: tuple[str, ...] = TRACKERS) -> dict:
    from lockctl.engine import Engine, EngineConfig

    results: dict[str, dict] = {}
    with tempfile.TemporaryDirectory() as tmp:
        engine = Engine(EngineConfig(vehicle="sim", out_dir=Path(tmp), tracker="mosse"))
        engine.start()
        try:
            engine.set_mode("ALT_HOLD")
            engine.arm()
            deadline = time.monotonic() + 15
            while engine.latest_frame() is None and time.monotonic() < deadline:
                time.sleep(0.05)
            while engine.truth_box() is None and time.monotonic() < deadline:
                time.sleep(0.05)
            home = engine.truth_box()
            first_lock_ms = _recentre(engine, home, seconds=0.5)  # the process's first lock
            for name in ("mosse", *[t for t in trackers if t != "mosse"]):
                results[name] = _lock_for(engine, name, seconds, home)
            realtime = engine.realtime
        finally:
            engine.close()
    base = results["mosse"]["added_ms_p99"]
    for r in results.values():
        r["ratio_added_p99"] = round(r["added_ms_p99"] / base, 2) if base else None
    worst = max(r["added_ms_p99"] for r in results.values())
    later = statistics.median(r["start_lock_ms"] for r in results.values())
    import os

    return {
        "load_average_1min": round(os.getloadavg()[0], 2),
        "control_thread_sched_fifo": realtime,
        "trackers": results,
        "baseline": "mosse",
        "worst_added_ms_p99": worst,
        "target_added_ms_p99": 3.0,
        "meets_target": worst < 3.0,
        "seconds_per_tracker": seconds,
        "first_start_lock_ms": round(first_lock_ms, 1),
        "median_start_lock_ms": round(later, 1),
        "ratio_first_start_lock": round(first_lock_ms / later, 2) if later else None,
    }


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--seconds", type=float, default=4.0)
    p.add_argument("--trackers", default=",".join(TRACKERS))
    args = p.parse_args(argv)
    res = run(args.seconds, tuple(t for t in args.trackers.split(",") if t))
    print(
        f"{'tracker':11s} {'fps':>5s} {'update':>7s} {'wait50':>7s} {'added50':>8s} "
        f"{'added99':>8s} {'total99':>8s} {'ratio':>6s} end"
    )
    for name, r in res["trackers"].items():
        print(
            f"{name:11s} {r['processed_fps']:5.1f} {r['update_ms_median'] or 0:7.2f} "
            f"{r['wait_ms_p50']:7.2f} {r['added_ms_p50']:8.3f} {r['added_ms_p99']:8.3f} "
            f"{r['total_ms_p99']:8.2f} {r['ratio_added_p99'] or 0:6.2f} "
            f"{r['ended_state']} after {r['seconds_locked']:.1f} s"
        )
    print(json.dumps({k: v for k, v in res.items() if k != "trackers"}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
