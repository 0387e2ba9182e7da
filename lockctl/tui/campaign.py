"""The campaign of ``rovlock live --out DIR`` when DIR has a plan (recorder/plan.py).

The app holds one :class:`CampaignDriver`.  It knows the plan and where the campaign
stands (recorder/campaign.py, re-read after every run), and drives each lock of the
campaign:

- the lock's start (the app's ``start_lock`` answered) starts the run's clock and the
  protocol's schedule (lockctl/disturbance_schedule.py: the same steps the simulator's pole pushes
  by; with the simulator its disturbance is restarted then, so the pushes follow the
  cues);
- every poll (10 a second) gives the cue ("next: yaw +30 deg in 3 s", then "NOW: ...") and,
  at the plan's duration, asks the engine once for ``stop_lock("planned")``: the engine's
  stop path, neutral first, as every stop;
- ``m`` marks the cued step done: a ``mark`` event with the step's name and the time
  from its cue (its planned start) to the key, through ``engine.mark``;
- the end of the lock (any way: planned, ``s``, e-stop, a failsafe the operator stops)
  gives the finished recording to the verdict card; the card's keep/discard is written
  into the plan file.

It has no Textual in it: the app calls it and shows what it returns.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from lockctl.core.lock_state import LockState
from lockctl.disturbance_schedule import Cue, Step, next_cue, schedule
from lockctl.engine.config import EngineSnapshot
from recorder.campaign import Campaign, Cell, campaign_state
from recorder.plan import Plan, load_plan, set_verdict

#: a run's planned stop is asked for once; if the lock is still on this long after, again
RETRY_STOP_S = 2.0


@dataclass
class ActiveRun:
    """The lock of the campaign in progress."""

    series: str
    started: float  # time.monotonic() when the lock was confirmed
    steps: tuple[Step, ...]
    recording: str = ""
    marked: int = 0
    stop_asked: float = 0.0  # monotonic time of the planned stop request (0: not yet)
    was_locked: bool = True
    marks: list[tuple[str, float]] = field(default_factory=list)

    def elapsed(self, now: float) -> float:
        return now - self.started

    def cue(self, now: float) -> Cue | None:
        return next_cue(self.steps, self.marked, self.elapsed(now))


class CampaignDriver:
    def __init__(
        self,
        folder: Path,
        plan: Plan,
        *,
        duration_s: float | None = None,
        timing: dict[str, float] | None = None,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.folder = folder
        self.plan = plan
        #: the planned duration of a run (the plan's; tests shorten it)
        self.duration_s = duration_s if duration_s is not None else plan.duration_s
        #: lockctl.disturbance_schedule.push_steps' keywords (None: the protocol's own timing; tests
        #: compress it, as SimConfig may for the simulator's pole)
        self.timing = dict(timing or {})
        self._clock = clock
        self._ended: dict[str, str] = {}  # file -> how it ended (cached: it never changes)
        self.state: Campaign = campaign_state(folder, plan, ended=self._ended)
        self.active: ActiveRun | None = None
        #: the recording whose card is due (set when a run ended, cleared by the app)
        self.finished: str | None = None

    @classmethod
    def for_folder(
        cls,
        folder: Path,
        *,
        duration_s: float | None = None,
        timing: dict[str, float] | None = None,
    ) -> CampaignDriver | None:
        plan = load_plan(folder)
        if plan is None:
            return None
        return cls(folder, plan, duration_s=duration_s, timing=timing)

    # -- the grid -------------------------------------------------------------------------
    def refresh(self) -> Campaign:
        plan = load_plan(self.folder)
        if plan is not None:
            self.plan = plan
        self.state = campaign_state(self.folder, self.plan, ended=self._ended)
        return self.state

    @property
    def next_cell(self) -> Cell | None:
        return self.state.next

    def in_plan(self, disturbance: str, object: str, tracker: str) -> bool:
        return self.plan.has_cell(disturbance, object, tracker)

    # -- a run ----------------------------------------------------------------------------
    def lock_started(self, snap: EngineSnapshot | None) -> None:
        """The engine confirmed a lock: the run's clock and its schedule start now."""
        series = snap.disturbance if snap is not None else "no"
        self.active = ActiveRun(
            series, self._clock(), schedule(series, self.duration_s, **self.timing)
        )
        if snap is not None and snap.recording:
            self.active.recording = snap.recording

    def mark_step(self) -> tuple[str, dict[str, float | str | int]] | None:
        """``m`` during a run with a schedule: (text, detail) of the step's mark event, and
        the step counts as done; None when no step is cued (then ``m`` is a plain mark)."""
        run = self.active
        if run is None:
            return None
        now = self._clock()
        cue = run.cue(now)
        if cue is None:
            return None
        late = round(run.elapsed(now) - cue.step.start_s, 3)  # negative: done early
        run.marked += 1
        run.marks.append((cue.step.name, late))
        detail: dict[str, float | str | int] = {
            "step": cue.step.name,
            "step_index": cue.position,
            "cue_to_key_s": late,
            "series": run.series,
        }
        return f"{cue.step.describe()} done", detail

    def poll(self, snap: EngineSnapshot) -> str | None:
        """One snapshot during the session; returns "stop" when the run is due to end by
        the plan (the app then asks the engine for ``stop_lock("planned")``)."""
        run = self.active
        if run is None:
            return None
        if snap.recording and not run.recording:
            run.recording = snap.recording
        locked = snap.state in (LockState.LOCKED, LockState.LOST)
        if not locked:
            self.active = None
            self.finished = run.recording or snap.recording
            return None
        now = self._clock()
        due = run.elapsed(now) >= self.duration_s
        if due and (not run.stop_asked or now - run.stop_asked >= RETRY_STOP_S):
            run.stop_asked = now
            return "stop"
        return None

    def cue_text(self) -> str:
        """The cue line while a run is on ("" otherwise)."""
        run = self.active
        if run is None:
            return ""
        now = self._clock()
        elapsed = run.elapsed(now)
        left = max(0.0, self.duration_s - elapsed)
        head = f"{run.series}-disturb  {elapsed:4.0f}/{self.duration_s:.0f} s, ends in {left:.0f} s"
        cue = run.cue(now)
        if not run.steps:
            return head
        if cue is None:
            return f"{head}  all {len(run.steps)} steps marked"
        return f"{head}  {cue.text()}  [{run.marked}/{len(run.steps)}]"

    def record_verdict(self, filename: str, verdict: str, *, ended: str, marked: int) -> None:
        """The card's answer into the plan file (atomically), then the grid again."""
        self.plan = set_verdict(self.folder, filename, verdict, ended=ended, marked=marked)
        self.refresh()
