"""Helpers of the UI tests: bounded waits on the running app (no sleeps as logic)."""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

from fake_engine import FakeEngine


async def wait_for(
    pilot: Any, cond: Callable[[], object], timeout: float = 10.0, what: str = ""
) -> None:
    """Let the app run until cond() holds; fail after timeout."""
    deadline = time.monotonic() + timeout
    while not cond():
        if time.monotonic() > deadline:
            msg = f"timed out after {timeout} s waiting for {what or cond}"
            raise AssertionError(msg)
        await pilot.pause(0.02)


async def ready(pilot: Any, engine: FakeEngine) -> None:
    """Started, first frame drawn and first snapshot shown."""
    app = pilot.app
    await wait_for(pilot, lambda: app.started, what="engine started")
    await settle(pilot, engine)


async def settle(pilot: Any, engine: FakeEngine) -> None:
    """Wait until the UI has shown the engine's current frame and a snapshot of it."""
    main = pilot.app.main
    await wait_for(pilot, lambda: main.camera.frame_seq == engine.seq, what="frame shown")
    await wait_for(pilot, lambda: main.telemetry.last_seq == engine.seq, what="snapshot shown")


async def advance(pilot: Any, engine: FakeEngine, n: int) -> None:
    """n engine frames, each one seen by the UI before the next (deterministic history)."""
    for _ in range(n):
        engine.advance()
        await settle(pilot, engine)
