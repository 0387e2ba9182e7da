"""The simulator's step responses follow the identified model and ArduSub's rate demand."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest

_SPEC = importlib.util.spec_from_file_location(
    "sim_step_response", Path(__file__).parents[2] / "perf" / "sim_step_response.py"
)
assert _SPEC is not None and _SPEC.loader is not None
probe = importlib.util.module_from_spec(_SPEC)
_SPEC.loader.exec_module(probe)


@pytest.mark.parametrize(
    ("axis", "mode", "stick"),
    [
        ("yaw", "MANUAL", 500),
        ("yaw", "ALT_HOLD", 500),
        ("yaw", "ALT_HOLD", 1000),
        ("heave", "MANUAL", 300),
        ("heave", "MANUAL", 0),
    ],
)
def test_simulator_matches_the_identified_prediction(axis: str, mode: str, stick: int) -> None:
    sim = probe.simulate(axis, mode, stick, seed=1)
    assert sim == pytest.approx(probe.predict(axis, mode, stick), rel=0.07)


def test_figures_beside_sitl_are_the_documented_ones() -> None:
    # docs/sim-vehicle.md "Step responses": within 30 % of SITL in ALT_HOLD at r = 500
    # and 1000; MANUAL turns 1.3-3x faster than SITL (its rotational drag, explained there)
    assert probe.simulate("yaw", "ALT_HOLD", 500) == pytest.approx(
        probe.SITL[("yaw", "ALT_HOLD", 500)], rel=0.3
    )
    assert probe.simulate("yaw", "MANUAL", 1000) > 1.2 * probe.SITL[("yaw", "MANUAL", 1000)]
    assert probe.simulate("yaw", "ALT_HOLD", 150) == pytest.approx(0.0, abs=1.0)  # dead zone
