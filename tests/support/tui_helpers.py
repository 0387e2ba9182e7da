"""Helpers of the UI tests: bounded waits on the running app (no sleeps as logic)."""

from __future__ import annotations

from typing import Any

from tests.support.fake_engine import FakeEngine
from tests.support.wait import wait_until_async


async def ready(pilot: Any, engine: FakeEngine) -> None:
    """Started, first frame drawn and first snapshot shown."""
    app = pilot.app
    await wait_until_async(pilot, lambda: app.started, what="engine started")
    await settle(pilot, engine)


async def settle(pilot: Any, engine: FakeEngine) -> None:
    """Wait until the UI has shown the engine's current frame and a snapshot of it."""
    main = pilot.app.main
    await wait_until_async(pilot, lambda: main.camera.frame_seq == engine.seq, what="frame shown")
    await wait_until_async(
        pilot, lambda: main.telemetry.last_seq == engine.seq, what="snapshot shown"
    )


async def advance(pilot: Any, engine: FakeEngine, n: int) -> None:
    """n engine frames, each one seen by the UI before the next (deterministic history)."""
    for _ in range(n):
        engine.advance()
        await settle(pilot, engine)
