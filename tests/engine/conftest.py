"""Fixtures of the engine tests: a fake ArduSub and a fake camera over loopback UDP."""

from __future__ import annotations

import sys
from collections.abc import Iterator
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent))

# wait_for lives in engine_fakes: ``from conftest import`` finds another folder's conftest
# when several test folders run in one session
from engine_fakes import FakeArduSub, FakeCamera, wait_for  # noqa: F401


@pytest.fixture
def fake() -> Iterator[FakeArduSub]:
    f = FakeArduSub()
    yield f
    f.close()


@pytest.fixture
def camera() -> Iterator[FakeCamera]:
    cam = FakeCamera().start()
    yield cam
    cam.close()
