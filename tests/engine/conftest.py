"""Fixtures of the engine tests: a fake ArduSub and a fake camera over loopback UDP."""

from __future__ import annotations

from collections.abc import Iterator

import pytest

from tests.support.engine_fakes import FakeArduSub, FakeCamera
from tests.support.wait import wait_until  # noqa: F401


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
