"""Figures for docs/tui.md: each --graphics mode with the real engine and simulator, idle.

Not a test (nothing asserted): the UI's event-loop lag, key-to-moved-box latency,
pictures per second, the view's compose+encode time per picture, and the bytes
a Kitty terminal would receive, for each mode at 80x24 and 160x48, headless.

    .venv/bin/python tests/tui/measure_graphics.py [halfblock kitty sixel]
"""

from __future__ import annotations

import asyncio
import io
import json
import statistics
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

SECONDS = 4.0


async def measure(mode: str, size: tuple[int, int], seconds: float = SECONDS) -> dict[str, Any]:
    from textual import events

    from lockctl.engine import EngineConfig
    from lockctl.tui.app import make_app

    out, real = io.StringIO(), sys.__stdout__
    sys.__stdout__ = out  # type: ignore[misc]  # Kitty commands go around Textual: count them
    try:
        with tempfile.TemporaryDirectory() as tmp:
            config = EngineConfig(vehicle="sim", out_dir=Path(tmp), tracker="mosse")
            app = make_app(config, graphics=mode)
            async with app.run_test(size=size) as pilot:
                camera = app.main.camera
                deadline = time.monotonic() + 40
                while camera.frame_seq < 0 and time.monotonic() < deadline:
                    await pilot.pause(0.05)
                await pilot.pause(0.5)
                pictures0, sent0 = getattr(camera, "pictures", 0), len(out.getvalue())
                lags: list[float] = []
                keys: list[float] = []
                encode: list[float] = []
                end = time.monotonic() + seconds
                while time.monotonic() < end:
                    t0 = time.perf_counter()
                    await asyncio.sleep(0.02)
                    lags.append((time.perf_counter() - t0 - 0.02) * 1e3)
                    encode.append(getattr(camera, "last_encode_s", 0.0) * 1e3)
                    if len(lags) % 10 == 0:  # a key every ~0.2 s: time until the box moved
                        before, k0 = camera.draft, time.perf_counter()
                        app.post_message(events.Key("right" if len(lags) % 20 else "left", None))
                        while camera.draft == before and time.perf_counter() - k0 < 2:
                            await asyncio.sleep(0.001)
                        keys.append((time.perf_counter() - k0) * 1e3)
                pictures = getattr(camera, "pictures", 0) - pictures0
                sent = len(out.getvalue()) - sent0
                await pilot.press("q")
                while app.is_running and time.monotonic() < end + 20:
                    await pilot.pause(0.05)
    finally:
        sys.__stdout__ = real  # type: ignore[misc]
    lags.sort()
    return {
        "mode": mode,
        "size": f"{size[0]}x{size[1]}",
        "pictures_per_s": round(pictures / seconds, 1),
        "compose_encode_ms_median": round(statistics.median(encode), 1),
        "loop_lag_ms_p50": round(statistics.median(lags), 1),
        "loop_lag_ms_p95": round(lags[int(0.95 * (len(lags) - 1))], 1),
        "loop_lag_ms_max": round(lags[-1], 1),
        "key_to_box_ms_median": round(statistics.median(keys), 1),
        "key_to_box_ms_max": round(max(keys), 1),
        "kitty_kB_per_s": round(sent / seconds / 1e3),
    }


if __name__ == "__main__":
    for size in [(80, 24), (160, 48)]:
        for mode in sys.argv[1:] or ["halfblock", "kitty", "sixel"]:
            print(json.dumps(asyncio.run(measure(mode, size))), flush=True)
