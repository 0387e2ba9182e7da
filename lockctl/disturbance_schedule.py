"""The disturbance protocol of a run: what the person at the pool does, and when.

One definition, shared by the simulator's pole (:mod:`lockctl.sim.disturbance` builds its
pushes from :func:`schedule`) and by the campaign's cues in ``rovlock live`` (the operator
sees "next: yaw +30 deg in 3 s" and presses ``m`` when the push is done): the same names,
order and timing.

- ``with``: the paper's pushes, yaw + then -, surge + then -, sway + then -, heave + then -,
  about 30 deg and 30 cm; the first starts ``disturb_start_s`` into the run, each lasts
  ``push_duration_s`` and is followed by ``push_pause_s`` of quiet (the SimConfig values).
- ``bubble``: a start cue at ``disturb_start_s`` and a stop cue ``disturb_start_s`` before
  the run's planned end (the bubbles and the pole run in between).
- ``no``: nothing to do.

Times are seconds from the schedule's origin: the lock's start in a campaign, the world's
origin (or the last ``set_disturbance``) in the simulator.
"""

from __future__ import annotations

import math
from typing import NamedTuple

PHASES = ("yaw+", "yaw-", "surge+", "surge-", "sway+", "sway-", "heave+", "heave-")
"""The paper's push sequence, in order; these strings are the ground truth's ``phase``."""

BUBBLE_STEPS = ("bubbles start", "bubbles stop")

# the protocol's timing and sizes (SimConfig's defaults are these)
DISTURB_START_S = 5.0
PUSH_DURATION_S = 1.5
PUSH_PAUSE_S = 4.0
PUSH_DISTANCE_M = 0.30
PUSH_ANGLE_DEG = 30.0


class Step(NamedTuple):
    """One cued step: its name (a PHASES entry or a BUBBLE_STEPS one), when it starts and
    ends (s from the origin) and, for a push, its signed size (m, or rad for yaw)."""

    name: str
    start_s: float
    end_s: float
    size: float = 0.0

    @property
    def axis(self) -> str:
        return self.name[:-1] if self.name in PHASES else ""

    def describe(self) -> str:
        """``yaw +30 deg``, ``surge -30 cm``, ``bubbles start``."""
        if not self.axis:
            return self.name
        sign = "+" if self.size >= 0 else "-"
        if self.axis == "yaw":
            return f"yaw {sign}{abs(math.degrees(self.size)):.0f} deg"
        return f"{self.axis} {sign}{abs(self.size) * 100:.0f} cm"


def push_steps(
    *,
    start_s: float = DISTURB_START_S,
    duration_s: float = PUSH_DURATION_S,
    pause_s: float = PUSH_PAUSE_S,
    distance_m: float = PUSH_DISTANCE_M,
    angle_deg: float = PUSH_ANGLE_DEG,
    severity: float = 1.0,
) -> tuple[Step, ...]:
    """The ``with`` series' pushes, in order (the simulator's pole follows these)."""
    steps = []
    for i, phase in enumerate(PHASES):
        size = severity * (math.radians(angle_deg) if phase.startswith("yaw") else distance_m)
        begin = start_s + i * (duration_s + pause_s)
        steps.append(Step(phase, begin, begin + duration_s, size if phase[-1] == "+" else -size))
    return tuple(steps)


def schedule(series: str, run_s: float, **timing: float) -> tuple[Step, ...]:
    """The cued steps of a run of ``series`` (no, bubble, with) planned for ``run_s``
    seconds; ``timing``: push_steps' keywords (the simulator passes its SimConfig's).
    Steps that would start after the run's end are left out."""
    if series == "with":
        return tuple(s for s in push_steps(**timing) if s.start_s < run_s)
    if series == "bubble":
        start = float(timing.get("start_s", DISTURB_START_S))
        stop = max(start, run_s - start)
        return (Step(BUBBLE_STEPS[0], start, start), Step(BUBBLE_STEPS[1], stop, stop))
    return ()


class Cue(NamedTuple):
    """What the operator is told now: the step to do next (or being done), its position, and
    the seconds until it starts (negative once it is due)."""

    step: Step
    position: int
    in_s: float

    def text(self) -> str:
        """``next: yaw +30 deg in 3 s``, then ``NOW: yaw +30 deg (m when done)``."""
        if self.in_s > 0:
            return f"next: {self.step.describe()} in {math.ceil(self.in_s)} s"
        return f"NOW: {self.step.describe()} (m when done)"


def next_cue(steps: tuple[Step, ...], done: int, elapsed_s: float) -> Cue | None:
    """The cue after ``done`` steps were marked, ``elapsed_s`` after the origin; None when
    every step is marked."""
    if done >= len(steps):
        return None
    step = steps[done]
    return Cue(step, done, step.start_s - elapsed_s)
