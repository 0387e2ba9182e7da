"""The simulator's pole pushes by the one schedule the campaign cues (lockctl.disturbance_schedule):
the same names, order, timing and sizes."""

from __future__ import annotations

import math

from lockctl.disturbance_schedule import PHASES, Step, next_cue, push_steps, schedule
from lockctl.sim.config import SimConfig
from lockctl.sim.disturbance import Disturbance
from lockctl.sim.physics import STANDARD


def test_the_simulators_pushes_are_the_protocols_steps() -> None:
    for config in (SimConfig(), SimConfig(disturb_start_s=2.0, push_pause_s=1.0, severity=0.5)):
        sim = Disturbance(config, STANDARD, "with", origin_ns=3_000_000_000)
        steps = schedule(
            "with",
            3600.0,
            start_s=config.disturb_start_s,
            duration_s=config.push_duration_s,
            pause_s=config.push_pause_s,
            severity=config.severity,
        )
        assert [p.phase for p in sim.pushes] == [s.name for s in steps] == list(PHASES)
        for push, step in zip(sim.pushes, steps, strict=True):
            assert push.start_ns - 3_000_000_000 == round(step.start_s * 1e9)
            assert push.end_ns - 3_000_000_000 == round(step.end_s * 1e9)
            assert math.isclose(push.displacement, step.size)


def test_cue_text_counts_down_then_says_now() -> None:
    steps = push_steps()
    assert steps[0].describe() == "yaw +30 deg" and steps[3].describe() == "surge -30 cm"
    cue = next_cue(steps, 0, 2.2)
    assert cue is not None and cue.text() == "next: yaw +30 deg in 3 s"
    cue = next_cue(steps, 0, 5.1)
    assert cue is not None and cue.text().startswith("NOW: yaw +30 deg")
    assert next_cue(steps, 8, 60.0) is None


def test_bubble_and_no_series() -> None:
    assert schedule("no", 60.0) == ()
    assert schedule("bubble", 60.0) == (
        Step("bubbles start", 5.0, 5.0),
        Step("bubbles stop", 55.0, 55.0),
    )
    assert [s.name for s in schedule("with", 20.0)] == ["yaw+", "yaw-", "surge+"]
