"""Closed loop per axis on a simple plant: converges with the documented signs, and
diverges when that one axis's sign is flipped (so the test can tell)."""

from __future__ import annotations

import pytest

from lockctl.core import control
from lockctl.core.control import AxisGains, Controller, Gains
from lockctl.core.deviation import compute_deviation
from tests.support.plant import Plant

DT = 1.0 / 30.0
# gains for this plant (speed 1 m/s full scale, target 2 m ahead, 75 px wide)
GAINS = Gains(
    x=AxisGains(20.0, 6.0),
    y=AxisGains(3.0, 0.9),
    z=AxisGains(3.0, 0.9),
    r=AxisGains(600.0, 180.0),
)
# one displacement per axis, the deviation it shows up in, and a steady drift that
# keeps pushing the same way (index into Plant.drift, amount)
CASES = {
    "x": ("n", -0.3, "ds", 0, -0.03),  # pushed back 30 cm: target smaller, dS > 0
    "y": ("e", 0.3, "dx", 1, 0.03),  # pushed right 30 cm: target drifts left, dX > 0
    "z": ("d", 0.3, "dy", 2, 0.03),  # pushed down 30 cm: target drifts up, dY > 0
    "r": ("psi", 0.4, "dyaw", 3, 0.03),  # turned 0.4 rad clockwise: dYaw > 0
}


def _run(axis: str, seconds: float = 15.0, gains: Gains = GAINS) -> tuple[float, float]:
    """(initial |deviation|, final |deviation|) on the axis; final inf when lost."""
    plant = Plant()
    ref_box, ref_yaw = plant.box(), plant.psi
    assert ref_box is not None
    attr, offset, field, drift_axis, drift_amount = CASES[axis]
    setattr(plant, attr, getattr(plant, attr) + offset)
    plant.drift[drift_axis] = drift_amount
    ctl = Controller(gains, limit=600)
    first = None
    dev = None
    for _ in range(int(seconds / DT)):
        box = plant.box()
        if box is None or abs(plant.psi) > 3.0:
            return abs(first or 0.0), float("inf")
        dev = compute_deviation(ref_box, box, plant.psi, ref_yaw)
        if first is None:
            first = getattr(dev, field)
            assert first > 0, f"{axis}: the displacement should give a positive {field}"
        plant.step(ctl.update(dev, DT).command, DT)
    assert dev is not None and first is not None
    return abs(first), abs(getattr(dev, field))


@pytest.mark.parametrize("axis", control.AXES)
def test_axis_converges_with_the_documented_sign(axis: str) -> None:
    first, last = _run(axis)
    assert last < 0.02 * first, f"{axis}: {first:.3g} -> {last:.3g}"


@pytest.mark.parametrize("axis", control.AXES)
def test_integral_removes_the_steady_offset_of_a_drift(axis: str) -> None:
    # P only leaves an offset against the drift; the I term with its sign removes it
    _, with_i = _run(axis)
    p_only = Gains(**{a: AxisGains(getattr(GAINS, a).kp, 0.0) for a in control.AXES})
    _, without_i = _run(axis, gains=p_only)
    assert without_i > 5 * with_i, f"{axis}: P only {without_i:.3g}, PI {with_i:.3g}"


@pytest.mark.parametrize("axis", control.AXES)
def test_axis_runs_away_with_the_sign_flipped(axis: str, monkeypatch) -> None:
    monkeypatch.setitem(control.SIGNS, axis, -control.SIGNS[axis])
    first, last = _run(axis, seconds=5.0)
    assert last > first, f"{axis}: {first:.3g} -> {last:.3g} even with the wrong sign"
