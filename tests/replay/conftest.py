"""Recordings for the replay tests, made once per test process (see make_recording.py)."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import pytest

from tests.support.make_recording import make_recording


@pytest.fixture(scope="session")
def recording(tmp_path_factory: pytest.TempPathFactory) -> Callable[..., Path]:
    """``recording(tracker, **kw)`` -> a finished .mcap, cached by its arguments."""
    cache: dict[tuple, Path] = {}

    def make(tracker: str, **kw: object) -> Path:
        key = (tracker, *sorted(kw.items()))
        if key not in cache:
            folder = tmp_path_factory.mktemp(f"rec-{tracker}")
            cache[key] = make_recording(folder, tracker, **kw)  # type: ignore[arg-type]
        return cache[key]

    return make
