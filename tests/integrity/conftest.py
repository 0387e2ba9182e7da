"""Damaged copies of real recordings (made by the real writer), for the integrity tests."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import pytest

from tests.support.damage import make_clean


@pytest.fixture(scope="session")
def clean(tmp_path_factory: pytest.TempPathFactory) -> Callable[[str], Path]:
    """``clean(name)``: a finished lock session (60 frames, KCF, small chunks) under
    ``name``, made once per test process by the real writer."""
    made: dict[str, Path] = {}

    def get(name: str = "no-disturb-s-kcf.mcap") -> Path:
        if name not in made:
            made[name] = make_clean(tmp_path_factory.mktemp("clean"), name)
        return made[name]

    return get
