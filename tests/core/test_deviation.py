"""Deviations computed by hand, the paper's centre typo fixed, yaw wrapped to [-pi, pi)."""

from __future__ import annotations

import math

import pytest

from lockctl.core.deviation import Deviation, compute_deviation, wrap_pi
from lockctl.errors import LockctlError
from lockctl.geometry import Box


def test_same_box_same_yaw_is_zero() -> None:
    b = Box(100.0, 50.0, 80.0, 60.0)
    assert compute_deviation(b, b, 1.0, 1.0) == Deviation(0.0, 0.0, 0.0, 0.0)


def test_by_hand() -> None:
    ref = Box(100.0, 100.0, 100.0, 80.0)  # centre (150, 140)
    cur = Box(90.0, 130.0, 80.0, 60.0)  # centre (130, 160)
    d = compute_deviation(ref, cur, yaw=0.30, ref_yaw=0.10)
    assert d.dx == pytest.approx(150 - 130)  # 20: target drifted left
    assert d.dy == pytest.approx(140 - 160)  # -20: target drifted down
    assert d.ds == pytest.approx((100 - 80) / 2 + (80 - 60) / 2)  # 20: target smaller
    assert d.dyaw == pytest.approx(0.20)
    assert d.position_error == pytest.approx(math.hypot(20, 20))


def test_centre_not_the_papers_typo() -> None:
    # a box that only grows about its centre has no centre deviation; the printed
    # formula (x+w)/2 would give (100+100)/2 - (90+120)/2 = -5
    ref = Box(100.0, 100.0, 100.0, 100.0)
    cur = Box(90.0, 90.0, 120.0, 120.0)
    d = compute_deviation(ref, cur, 0.0, 0.0)
    assert d.dx == 0.0 and d.dy == 0.0
    assert d.ds == pytest.approx(-20.0)


@pytest.mark.parametrize(
    ("yaw", "ref_yaw", "expected"),
    [
        (0.1, -0.1, 0.2),
        (math.radians(170), math.radians(-170), math.radians(-20)),  # across +-pi: short way
        (math.radians(-170), math.radians(170), math.radians(20)),
        (3 * math.pi / 2, 0.0, -math.pi / 2),
        (2 * math.pi, 0.0, 0.0),
        (7 * math.pi + 0.25, 0.0, -math.pi + 0.25),
    ],
)
def test_yaw_wraps_the_short_way(yaw: float, ref_yaw: float, expected: float) -> None:
    assert compute_deviation(Box(0, 0, 1, 1), Box(0, 0, 1, 1), yaw, ref_yaw).dyaw == (
        pytest.approx(expected, abs=1e-12)
    )


@pytest.mark.parametrize("a", [math.pi, -math.pi, 3 * math.pi, -5 * math.pi, 1e6, -1e6, 0.0])
def test_wrap_pi_range(a: float) -> None:
    w = wrap_pi(a)
    assert -math.pi <= w < math.pi
    assert math.isclose(math.cos(w), math.cos(a), abs_tol=1e-9)
    assert math.isclose(math.sin(w), math.sin(a), abs_tol=1e-9)


def test_non_finite_input_is_refused() -> None:
    with pytest.raises(LockctlError):
        wrap_pi(float("nan"))
    with pytest.raises(LockctlError, match="current box"):
        compute_deviation(Box(0, 0, 1, 1), Box(0, float("inf"), 1, 1), 0.0, 0.0)
