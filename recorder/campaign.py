"""Where a campaign stands: each cell of the plan against the recordings in the folder.

For each cell (disturbance, object, tracker) of ``recorder.plan.Plan``, the recordings
named for it (``recorder.naming``) are its runs.  A run is

- ``done``: complete, not discarded, and its lock ended by the operator (``operator``,
  ``relock``), by the plan (``planned``; the bench's ``end of run``), with the session
  (``shutdown``: ``rovlock lock --duration``, ``q``) or by losing the track (the paper's FAIL is a
  result: the run counts, its verdict says FAIL);
- ``failed``: complete and not discarded, but its lock was ended by something else than
  the experiment (a failsafe: link lost, video stalled, disk error; an engine error; the
  e-stop) or it holds no lock: it does not count, the cell needs another run;
- ``discarded``: the operator's discard on the verdict card (the file stays);

and a ``NAME.mcap.part`` is a run cut short by a crash (``rovlock recover`` finishes it).
``missing`` is how many runs the cell still needs; the next cell is the first, in the
plan's order, that needs one.  How a lock ended is read from its recording's
``/lock/event`` (``ended_of``).
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from recorder.errors import RecorderError
from recorder.naming import PART_SUFFIX, SUFFIX, parse_name
from recorder.plan import Plan

#: how a lock ended, by the first of these events in its recording
_FAILSAFES = ("link_lost", "video_stalled", "disk_error")
#: lock_stop reasons of a lock that held until it was ended on purpose: the operator's
#: stop or relock, the plan's duration, the bench's end, the session's end (rovlock
#: lock's --duration, q in rovlock live)
_HELD = ("operator", "planned", "end of run", "shutdown", "relock")


def ended_of(path: Path) -> str:
    """How the lock of a recording ended: ``planned``, ``operator``, ``track lost: REASON``,
    ``failsafe: link_lost``, ``e-stop``, ``error: ...``, ``no lock``, ``incomplete``,
    ``unreadable: ...``."""
    from recorder.read.reader import open_recording

    try:
        with open_recording(path, strict=False) as rec:
            if rec.truncated:
                return "incomplete"
            locked = False
            for r in rec.records(["/lock/event"], skip_damaged=True):
                kind = r.kind
                try:
                    detail: dict[str, Any] = json.loads(r.detail or "{}")
                except ValueError:
                    detail = {}
                if kind == "lock_start":
                    locked = True
                elif kind == "track_lost":
                    return f"track lost: {detail.get('reason', '?')}"
                elif kind in _FAILSAFES and locked:
                    return f"failsafe: {kind}"
                elif kind == "error":
                    return f"error: {detail.get('error', '?')}"
                elif kind == "estop":
                    return "e-stop"
                elif kind == "lock_stop":
                    return str(detail.get("reason", "operator"))
            return "no stop recorded" if locked else "no lock"
    except Exception as exc:  # noqa: BLE001 - a damaged file is a state, not a crash
        return f"unreadable: {exc}"


def counts(ended: str) -> bool:
    """Whether a run that ended so counts toward its cell (see the module docstring)."""
    return ended in _HELD or ended.startswith("track lost")


@dataclass
class Run:
    file: str
    repeat: int
    ended: str
    verdict: str  # keep, discard, "" (no card answered)

    @property
    def state(self) -> str:
        if self.verdict == "discard":
            return "discarded"
        return "done" if counts(self.ended) else "failed"

    def to_json(self) -> dict[str, Any]:
        return {
            "file": self.file,
            "repeat": self.repeat,
            "ended": self.ended,
            "verdict": self.verdict,
            "state": self.state,
        }


@dataclass
class Cell:
    disturbance: str
    object: str
    tracker: str
    wanted: int
    runs: list[Run] = field(default_factory=list)
    parts: list[str] = field(default_factory=list)

    @property
    def key(self) -> tuple[str, str, str]:
        return (self.disturbance, self.object, self.tracker)

    @property
    def name(self) -> str:
        return f"{self.disturbance}-disturb-{self.object}-{self.tracker}"

    def of(self, state: str) -> list[Run]:
        return [r for r in self.runs if r.state == state]

    @property
    def missing(self) -> int:
        return max(0, self.wanted - len(self.of("done")))

    def to_json(self) -> dict[str, Any]:
        return {
            "cell": self.name,
            "disturbance": self.disturbance,
            "object": self.object,
            "tracker": self.tracker,
            "wanted": self.wanted,
            "done": len(self.of("done")),
            "failed": len(self.of("failed")),
            "discarded": len(self.of("discarded")),
            "parts": self.parts,
            "missing": self.missing,
            "runs": [r.to_json() for r in self.runs],
        }


@dataclass
class Campaign:
    plan: Plan
    cells: list[Cell]
    outside: list[str]  # recordings of the folder that are no cell of the plan

    @property
    def next(self) -> Cell | None:
        return next((c for c in self.cells if c.missing), None)

    def cell(self, key: tuple[str, str, str]) -> Cell | None:
        return next((c for c in self.cells if c.key == key), None)

    @property
    def complete(self) -> bool:
        return self.next is None

    def to_json(self) -> dict[str, Any]:
        nxt = self.next
        return {
            "plan": {k: v for k, v in self.plan.to_json().items() if k != "runs"},
            "cells": [c.to_json() for c in self.cells],
            "next": nxt.name if nxt is not None else None,
            "complete": self.complete,
            "runs_done": sum(len(c.of("done")) for c in self.cells),
            "runs_wanted": sum(c.wanted for c in self.cells),
            "outside_plan": self.outside,
        }


def campaign_state(
    folder: str | Path, plan: Plan, *, ended: dict[str, str] | None = None
) -> Campaign:
    """The plan's cells against ``folder``'s recordings (top level only, as live writes).
    ``ended``: file name -> how it ended, already known (the UI caches them; a file's end
    does not change once it is finished)."""
    folder = Path(folder)
    cells = {
        key: Cell(*key, wanted=plan.repeats) for key in plan.cells()
    }  # dicts keep the plan's order
    outside: list[str] = []
    try:
        entries = sorted(folder.iterdir(), key=lambda p: p.name)
    except OSError as exc:
        msg = f"{folder} cannot be listed: {exc.strerror or exc}"
        raise RecorderError(msg) from None
    for p in entries:
        name = p.name
        if not (name.endswith(SUFFIX) or name.endswith(PART_SUFFIX)) or not p.is_file():
            continue
        try:
            acq = parse_name(name)
        except RecorderError:
            outside.append(name)
            continue
        cell = cells.get((acq.disturbance, acq.object, acq.tracker))
        if cell is None:
            outside.append(name)
            continue
        if name.endswith(PART_SUFFIX):
            cell.parts.append(name)
            continue
        how = ended.get(name) if ended is not None else None
        if how is None:
            how = ended_of(p)
            if ended is not None and how != "incomplete" and not how.startswith("unreadable"):
                ended[name] = how
        cell.runs.append(Run(name, acq.repeat, how, plan.verdict(name)))
    for cell in cells.values():
        cell.runs.sort(key=lambda r: r.repeat)
    return Campaign(plan, list(cells.values()), outside)
