"""The one bounded wait of the tests: poll a condition until it holds, fail at a deadline.

``wait_until`` sleeps between polls (threads, processes, sockets do the work);
``wait_until_async`` lets a Textual app run between polls (``pilot.pause``).  Both fail
the test with what was awaited, and ``state()`` when given, at the deadline: no wait in
the tests is unbounded.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import pytest


def _timed_out(
    timeout_s: float, what: str, cond: object, state: Callable[[], object] | None
) -> str:
    more = f": {state()}" if state is not None else ""
    return f"timed out after {timeout_s:g} s waiting for {what or cond}{more}"


def wait_until(
    cond: Callable[[], object],
    timeout_s: float = 5.0,
    what: str = "",
    *,
    poll_s: float = 0.01,
    state: Callable[[], object] | None = None,
) -> None:
    deadline = time.monotonic() + timeout_s
    while not cond():
        if time.monotonic() > deadline:
            pytest.fail(_timed_out(timeout_s, what, cond, state))
        time.sleep(poll_s)


async def wait_until_async(
    pilot: Any,
    cond: Callable[[], object],
    timeout_s: float = 10.0,
    what: str = "",
    *,
    poll_s: float = 0.02,
    state: Callable[[], object] | None = None,
) -> None:
    deadline = time.monotonic() + timeout_s
    while not cond():
        if time.monotonic() > deadline:
            pytest.fail(_timed_out(timeout_s, what, cond, state))
        await pilot.pause(poll_s)
