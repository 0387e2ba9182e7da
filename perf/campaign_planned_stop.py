"""Planned-stop precision: each lock's recorded duration (lock_start to lock_stop) against
the planned one, five runs of a 3 s plan in the real app (headless, 80x24) with the real
Engine and the built-in simulator.  The run's clock starts when the app sees the lock
confirmed and the stop is asked at the first poll (10 a second) past the duration, so a
planned lock is never short; the overshoot is that poll plus the request's way to the
engine.  Prints one line a run and the median overshoot.

Usage: python perf/campaign_planned_stop.py
"""

from __future__ import annotations

import asyncio
import shutil
import statistics
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "tui"))
from tui_helpers import wait_for

import lockctl.engine as engine_mod
from lockctl.cli.main import main as rovlock
from lockctl.tui.app import make_app
from lockctl.tui.screens.verdict import VerdictScreen

TMP = tempfile.mkdtemp(prefix="perf-planned-")
out = Path(TMP) / "pool"
rovlock(
    [
        "plan",
        "init",
        str(out),
        "--trackers",
        "kcf",
        "--objects",
        "s",
        "--disturbances",
        "no",
        "--repeats",
        "5",
        "--duration",
        "60",
    ]
)
over: list[float] = []


async def main():
    app = make_app(
        engine_mod.EngineConfig(vehicle="sim", out_dir=out, tracker="kcf"), campaign_duration_s=3.0
    )
    async with app.run_test(size=(80, 24)) as pilot:
        await wait_for(pilot, lambda: app.main.camera.frame_seq >= 0, timeout=40)
        for i in range(5):
            n = app.card_shown
            await pilot.press("c", "enter")
            await wait_for(pilot, lambda n=n: app.card_shown > n, timeout=30)
            await wait_for(pilot, lambda: isinstance(app.screen, VerdictScreen))
            c = app.screen.card
            over.append(c.lock_s - 3.0)
            print(
                f"run {i + 1}: lock {c.lock_s:.3f} s (planned 3.0), ended {c.ended}, "
                f"{c.processed_fps:.1f} fps",
                file=sys.stdout,
            )
            await pilot.press("k")
            await pilot.pause(0.3)
        await pilot.press("q")
        await wait_for(pilot, lambda: not app.is_running, timeout=20)


asyncio.run(main())
print(
    f"median overshoot {statistics.median(over) * 1e3:.0f} ms, max {max(over) * 1e3:.0f} ms "
    f"(ratio to the 100 ms poll: {statistics.median(over) / 0.1:.2f})"
)
shutil.rmtree(TMP, ignore_errors=True)
