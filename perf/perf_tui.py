"""Is the terminal UI responsive while the engine runs the slowest tracker?

The real app (headless, 80x24) drives the real Engine with the built-in simulator.
For a few seconds each it measures, on the UI's own event loop:
  - loop lag: how late a 20 ms sleep wakes up (what a key press waits, at worst);
  - camera frames drawn per second (the view's own rate is 10);
  - key latency: from a key event to the moved box on the camera view.
Baseline: the same engine streaming while idle (no tracker).  Then locked with
Boosting, the slowest of the seven (~60 ms a frame at 640x480).

    .venv/bin/python perf/run.py --only tui
"""

from __future__ import annotations

import asyncio
import statistics
import tempfile
import time
from pathlib import Path
from typing import Any

SECONDS = 4.0


async def _measure(tracker: str | None, seconds: float) -> dict[str, Any]:
    from textual import events

    from lockctl.engine import EngineConfig
    from lockctl.tui.app import make_app

    with tempfile.TemporaryDirectory() as tmp:
        config = EngineConfig(vehicle="sim", out_dir=Path(tmp), tracker=tracker or "mosse")
        app = make_app(config)
        async with app.run_test(size=(80, 24)) as pilot:
            camera = app.main.camera
            deadline = time.monotonic() + 40
            while camera.frame_seq < 0 and time.monotonic() < deadline:
                await pilot.pause(0.05)
            if camera.frame_seq < 0:
                msg = "no camera frame within 40 s"
                raise RuntimeError(msg)
            if tracker is not None:
                await pilot.press("c", "enter")
                while app.main.state not in ("locked", "lost") and time.monotonic() < deadline:
                    await pilot.pause(0.05)
            lags: list[float] = []
            keys: list[float] = []
            seqs: set[int] = set()
            end = time.monotonic() + seconds
            while time.monotonic() < end:
                t0 = time.perf_counter()
                await asyncio.sleep(0.02)
                lags.append((time.perf_counter() - t0 - 0.02) * 1e3)
                seqs.add(camera.frame_seq)
                if len(lags) % 10 == 0:  # a key every ~0.2 s: time until the box moved
                    before = camera.draft
                    k0 = time.perf_counter()
                    app.post_message(events.Key("right" if len(lags) % 20 else "left", None))
                    while camera.draft == before and time.perf_counter() - k0 < 2:
                        await asyncio.sleep(0.001)
                    keys.append((time.perf_counter() - k0) * 1e3)
            state = app.main.state
            fps = float(getattr(app.main.snapshot, "processed_fps", 0.0))
            await pilot.press("q")
            while app.is_running and time.monotonic() < end + 20:
                await pilot.pause(0.05)
    lags.sort()
    return {
        "state": state,
        "engine_processed_fps": fps,
        "ui_frames_per_s": round(len(seqs) / seconds, 1),
        "loop_lag_ms_p50": round(statistics.median(lags), 2),
        "loop_lag_ms_p95": round(lags[int(0.95 * (len(lags) - 1))], 2),
        "loop_lag_ms_max": round(lags[-1], 2),
        "key_to_box_ms_median": round(statistics.median(keys), 2) if keys else None,
        "key_to_box_ms_max": round(max(keys), 2) if keys else None,
    }


def run() -> dict[str, Any]:
    idle = asyncio.run(_measure(None, SECONDS))
    slow = asyncio.run(_measure("boosting", SECONDS))

    def ratio(key: str) -> float | None:
        a, b = slow[key], idle[key]
        return round(a / b, 2) if a and b else None

    return {
        "baseline_idle_engine": idle,
        "locked_boosting": slow,
        "loop_lag_p95_ratio": ratio("loop_lag_ms_p95"),
        "key_to_box_median_ratio": ratio("key_to_box_ms_median"),
    }


if __name__ == "__main__":
    import json

    print(json.dumps(run(), indent=2))
