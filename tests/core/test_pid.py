"""PI behaviours, one per test, each with an explicit dt."""

from __future__ import annotations

import pytest

from lockctl.core.pid import PI
from lockctl.errors import LockctlError


def test_p_only() -> None:
    pi = PI(2.0, 0.0, output_limit=100.0)
    assert pi.update(10.0, 0.1) == pytest.approx(20.0)
    assert pi.update(-3.0, 0.1) == pytest.approx(-6.0)
    assert pi.i == 0.0 and pi.p == pytest.approx(-6.0)


def test_i_accumulates_error_times_dt() -> None:
    pi = PI(0.0, 0.5, output_limit=100.0)
    out = [pi.update(4.0, dt) for dt in (0.1, 0.1, 0.3)]
    # integral 0.4, 0.8, 2.0 -> I = 0.2, 0.4, 1.0
    assert out == pytest.approx([0.2, 0.4, 1.0])
    assert pi.i == pytest.approx(1.0)


def test_same_time_same_integral_whatever_the_frame_rate() -> None:
    slow, fast = PI(1.0, 2.0, output_limit=100.0), PI(1.0, 2.0, output_limit=100.0)
    for _ in range(10):
        slow.update(3.0, 0.1)
    for _ in range(40):
        fast.update(3.0, 0.025)
    assert slow.i == pytest.approx(fast.i) == pytest.approx(6.0)


def test_dt_zero_integrates_nothing() -> None:
    pi = PI(1.0, 1.0, output_limit=100.0)
    assert pi.update(5.0, 0.0) == pytest.approx(5.0)
    assert pi.i == 0.0


def test_output_is_limited_and_flagged() -> None:
    pi = PI(10.0, 0.0, output_limit=50.0)
    assert pi.update(20.0, 0.1) == 50.0 and pi.saturated
    assert pi.update(-20.0, 0.1) == -50.0 and pi.saturated
    assert pi.update(2.0, 0.1) == pytest.approx(20.0) and not pi.saturated
    assert pi.p == pytest.approx(20.0)


def test_windup_recovery_after_saturation() -> None:
    limit = 10.0
    # a loose I clamp, so only conditional integration can prevent the windup
    pi = PI(1.0, 1.0, output_limit=limit, integral_limit=1000.0)
    for _ in range(100):  # 10 s saturated at a large error (a naive I would reach 200)
        pi.update(20.0, 0.1)
    assert pi.saturated
    assert pi.i <= limit  # the I term did not grow while saturated
    # the error turns: the output leaves saturation at once instead of after ~100 s
    out = pi.update(-20.0, 0.1)
    assert out < limit
    steps = 1
    while pi.update(-5.0, 0.1) > 0:
        steps += 1
        assert steps < 30, "output stuck positive: integral wound up"


def test_integral_limit_clamps_the_i_term() -> None:
    pi = PI(0.0, 1.0, output_limit=100.0, integral_limit=3.0)
    for _ in range(50):
        pi.update(1.0, 0.1)
    assert pi.i == pytest.approx(3.0)
    pi.update(-1.0, 0.1)  # comes off the clamp at once
    assert pi.i == pytest.approx(2.9)


def test_reset() -> None:
    pi = PI(1.0, 1.0, output_limit=100.0)
    for _ in range(5):
        pi.update(3.0, 0.2)
    pi.reset()
    assert (pi.p, pi.i, pi.integral, pi.saturated) == (0.0, 0.0, 0.0, False)
    assert pi.update(1.0, 0.1) == pytest.approx(1.0 + 0.1)


def test_gain_change_keeps_the_i_term() -> None:
    pi = PI(1.0, 2.0, output_limit=100.0)
    pi.update(1.0, 1.0)
    assert pi.i == pytest.approx(2.0)
    pi.set_gains(1.0, 4.0)
    pi.update(0.0, 0.1)
    assert pi.i == pytest.approx(2.0)


@pytest.mark.parametrize(
    "kwargs",
    [
        {"kp": 1.0, "ki": 0.0, "output_limit": 0.0},
        {"kp": 1.0, "ki": 0.0, "output_limit": -5.0},
        {"kp": 1.0, "ki": 0.0, "output_limit": float("inf")},
        {"kp": -1.0, "ki": 0.0, "output_limit": 5.0},
        {"kp": 1.0, "ki": float("nan"), "output_limit": 5.0},
        {"kp": 1.0, "ki": 1.0, "output_limit": 5.0, "integral_limit": -1.0},
    ],
)
def test_bad_settings_are_refused(kwargs: dict) -> None:
    with pytest.raises(LockctlError):
        PI(**kwargs)


def test_bad_update_is_refused() -> None:
    pi = PI(1.0, 1.0, output_limit=5.0)
    with pytest.raises(LockctlError, match="dt"):
        pi.update(1.0, -0.1)
    with pytest.raises(LockctlError, match="error"):
        pi.update(float("nan"), 0.1)
