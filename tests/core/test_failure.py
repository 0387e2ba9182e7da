"""The failure detector: one case per reason, the order of reasons, config validation."""

from __future__ import annotations

import pytest

from lockctl.core.failure import REASONS, FailureConfig, FailureDetector
from lockctl.errors import LockctlError
from lockctl.geometry import Box

REF = Box(270.0, 190.0, 100.0, 100.0)  # centre (320, 240), diagonal 141.4


@pytest.fixture
def det() -> FailureDetector:
    d = FailureDetector(640, 480)
    d.reset(REF)
    return d


def test_a_box_near_the_reference_is_fine(det: FailureDetector) -> None:
    assert det.check(True, Box(275.0, 186.0, 104.0, 98.0)) == ""


@pytest.mark.parametrize(
    ("ok", "box", "reason"),
    [
        (False, REF, "tracker"),
        (True, Box(300, 200, 0, 0), "degenerate"),
        (True, Box(300, 200, 3.9, 50), "degenerate"),
        (True, Box(300, 200, float("inf"), 50), "degenerate"),
        (True, Box(570, 410, 100, 100), "outside"),  # centre in, but only 49 % of the area
        (True, Box(-60, -60, 100, 100), "outside"),  # centre outside
        (True, Box(300, 220, 45, 45), "shrink"),  # linear scale 0.45 < 0.5
        (True, Box(220, 140, 205, 205), "grow"),  # linear scale 2.05 > 2
    ],
)
def test_each_reason(det: FailureDetector, ok: bool, box: Box, reason: str) -> None:
    assert reason in REASONS
    assert det.check(ok, box) == reason


def test_jump_is_measured_from_the_last_good_box(det: FailureDetector) -> None:
    # 60 px per frame in small steps is fine; 75 px (> 0.5 * 141.4) in one frame is not
    for k in range(1, 4):
        assert det.check(True, Box(270.0 + 60 * k, 190.0, 100, 100)) == ""
    assert det.check(True, Box(270.0 + 180 + 75, 190.0, 100, 100)) == "jump"
    # the failed frame did not move the last good box: a box near it is fine again
    assert det.check(True, Box(270.0 + 185, 190.0, 100, 100)) == ""


def test_the_oracle_is_checked_without_the_jump_test() -> None:
    """The simulator's true box cannot be a re-detection: a fast true motion seen at a low
    frame rate is not a failure (lockctl.core.failure); the other tests still apply."""
    oracle = FailureDetector(640, 480, tracker="truth")
    oracle.reset(REF)
    assert oracle.check(True, Box(270.0 + 120, 190.0, 100, 100)) == ""  # 120 px > 70.7
    assert oracle.check(True, Box(360.0, 160.0, 160, 160)) == ""  # a 1.6x step in place too
    assert oracle.check(True, Box(570, 410, 100, 100)) == "outside"
    assert oracle.check(True, Box(300, 220, 45, 45)) == "shrink"
    assert oracle.check(False, REF) == "tracker"


def test_a_sudden_scale_step_is_a_jump(det: FailureDetector) -> None:
    assert det.check(True, Box(280.0, 200.0, 80, 80)) == ""  # scale 0.8 of the reference
    assert det.check(True, Box(255.0, 175.0, 130, 130)) == "jump"  # 1.625x in one frame


def test_the_flag_wins_over_the_box(det: FailureDetector) -> None:
    assert det.check(False, Box(0, 0, 0, 0)) == "tracker"


def test_thresholds_are_configurable() -> None:
    d = FailureDetector(640, 480, FailureConfig(min_scale=0.3))
    d.reset(REF)
    assert d.check(True, Box(300, 220, 40, 40)) == "jump"  # no shrink now, but a 2.5x step
    for size in (70.0, 50.0, 40.0):  # gradual: scale 0.4 is fine down to min_scale 0.3
        assert d.check(True, Box(320 - size / 2, 240 - size / 2, size, size)) == ""
    default = FailureDetector(640, 480)
    default.reset(REF)
    for size in (70.0, 50.0):
        assert default.check(True, Box(320 - size / 2, 240 - size / 2, size, size)) == ""
    assert default.check(True, Box(300, 220, 40, 40)) == "shrink"


def test_config_round_trip_and_validation() -> None:
    cfg = FailureConfig(max_jump=0.7)
    assert FailureConfig.from_dict(cfg.to_dict()) == cfg
    for bad in (
        {"min_scale": 1.2},
        {"max_scale": 0.9},
        {"min_inside": 1.5},
        {"max_jump": -1.0},
        {"max_step_scale": 1.0},
        {"min_size_px": float("nan")},
    ):
        with pytest.raises(LockctlError):
            FailureConfig(**bad)
    with pytest.raises(LockctlError, match="unknown failure threshold"):
        FailureConfig.from_dict({"nope": 1})


def test_misuse_is_an_error() -> None:
    d = FailureDetector(640, 480)
    with pytest.raises(LockctlError, match="before reset"):
        d.check(True, REF)
    with pytest.raises(LockctlError, match="reference box"):
        d.reset(Box(0, 0, 0, 10))
    with pytest.raises(LockctlError, match="frame size"):
        FailureDetector(0, 480)
