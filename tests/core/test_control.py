"""The deviation -> MANUAL_CONTROL mapping, its limits and the gains file."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from lockctl.core.control import (
    DEFAULT_GAINS,
    NEUTRAL,
    AxisGains,
    Controller,
    Gains,
    ManualControl,
)
from lockctl.core.deviation import Deviation
from lockctl.errors import LockctlError

P_ONLY = Gains(x=AxisGains(2, 0), y=AxisGains(3, 0), z=AxisGains(4, 0), r=AxisGains(500, 0))


def test_neutral() -> None:
    assert NEUTRAL == ManualControl(0, 0, 500, 0)
    assert Controller().update(Deviation(0, 0, 0, 0), 0.1).command == NEUTRAL


@pytest.mark.parametrize(
    ("dev", "expected"),
    [
        (Deviation(0, 0, 10, 0), ManualControl(20, 0, 500, 0)),  # smaller: forward
        (Deviation(0, 0, -10, 0), ManualControl(-20, 0, 500, 0)),  # bigger: back
        (Deviation(10, 0, 0, 0), ManualControl(0, -30, 500, 0)),  # drifted left: move left
        (Deviation(-10, 0, 0, 0), ManualControl(0, 30, 500, 0)),  # drifted right: move right
        (Deviation(0, 10, 0, 0), ManualControl(0, 0, 540, 0)),  # drifted up: rise
        (Deviation(0, -10, 0, 0), ManualControl(0, 0, 460, 0)),  # drifted down: dive
        (Deviation(0, 0, 0, 0.1), ManualControl(0, 0, 500, -50)),  # turned right: turn left
        (Deviation(0, 0, 0, -0.1), ManualControl(0, 0, 500, 50)),
    ],
)
def test_signs(dev: Deviation, expected: ManualControl) -> None:
    assert Controller(P_ONLY).update(dev, 0.1).command == expected


def test_terms_are_reported_signed_as_sent() -> None:
    gains = Gains(x=AxisGains(2, 1), y=AxisGains(3, 1), z=AxisGains(4, 1), r=AxisGains(500, 10))
    out = Controller(gains).update(Deviation(10, 10, 10, 0.1), 0.5)
    assert out.p == pytest.approx((20, -30, 40, -50))
    assert out.i == pytest.approx((5, -5, 5, -0.5))
    assert out.command == ManualControl(25, -35, 545, -51)  # -50.5 rounds away from zero
    assert out.saturated == (False, False, False, False)


def test_limits_and_z_range() -> None:
    ctl = Controller(P_ONLY, limit=1000)
    out = ctl.update(Deviation(-1e4, 1e4, 1e4, 3.0), 0.1)
    assert out.command == ManualControl(1000, 1000, 1000, -1000)
    assert out.saturated == (True, True, True, True)
    out = ctl.update(Deviation(1e4, -1e4, -1e4, -3.0), 0.1)
    assert out.command == ManualControl(-1000, -1000, 0, 1000)
    capped = Controller(P_ONLY, limit=300).update(Deviation(0, 1e4, 1e4, 0), 0.1).command
    assert capped == ManualControl(300, 0, 800, 0)


@pytest.mark.parametrize("limit", [0, -1, 1001, float("nan"), "600"])
def test_bad_limit(limit) -> None:
    with pytest.raises(LockctlError, match="limit"):
        Controller(limit=limit)


def test_reset_and_set_gains() -> None:
    ctl = Controller(
        Gains(x=AxisGains(0, 1), y=AxisGains(0, 1), z=AxisGains(0, 1), r=AxisGains(0, 1))
    )
    for _ in range(10):
        ctl.update(Deviation(10, 10, 10, 0.5), 0.1)
    assert ctl.update(Deviation(0, 0, 0, 0), 0.1).command != NEUTRAL
    ctl.reset()
    assert ctl.update(Deviation(0, 0, 0, 0), 0.1).command == NEUTRAL
    ctl.set_gains(P_ONLY)
    assert ctl.gains == P_ONLY
    assert ctl.update(Deviation(0, 0, 10, 0), 0.1).command.x == 20


def test_gains_json_round_trip(tmp_path: Path) -> None:
    path = tmp_path / "gains.json"
    DEFAULT_GAINS.save(path)
    assert Gains.load(path) == DEFAULT_GAINS
    data = json.loads(path.read_text())
    assert set(data) == {"x", "y", "z", "r"} and set(data["r"]) == {"kp", "ki"}
    assert Gains.from_dict(P_ONLY.to_dict()) == P_ONLY


@pytest.mark.parametrize(
    ("text", "words"),
    [
        ("{", "not JSON"),
        ('{"x": {"kp": 1, "ki": 0}}', "exactly the axes"),
        (
            '{"x": {"kp": 1}, "y": {"kp": 1, "ki": 0}, "z": {"kp": 1, "ki": 0},'
            ' "r": {"kp": 1, "ki": 0}}',
            "exactly kp and ki",
        ),
        (
            '{"x": {"kp": -1, "ki": 0}, "y": {"kp": 1, "ki": 0}, "z": {"kp": 1, "ki": 0},'
            ' "r": {"kp": 1, "ki": 0}}',
            ">= 0",
        ),
        (
            '{"x": {"kp": "a", "ki": 0}, "y": {"kp": 1, "ki": 0}, "z": {"kp": 1, "ki": 0},'
            ' "r": {"kp": 1, "ki": 0}}',
            "finite number",
        ),
    ],
)
def test_bad_gains_files(tmp_path: Path, text: str, words: str) -> None:
    path = tmp_path / "g.json"
    path.write_text(text)
    with pytest.raises(LockctlError, match=words):
        Gains.load(path)


def test_missing_gains_file(tmp_path: Path) -> None:
    with pytest.raises(LockctlError, match="cannot read gains file"):
        Gains.load(tmp_path / "none.json")
