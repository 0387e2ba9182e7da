"""The campaign's plan file: the grid of a pool day, and the operator's verdict on each run.

``DIR/rovlock-plan.json`` (written by ``rovlock plan init``, read by ``rovlock plan``,
``rovlock live --out DIR``, ``rovlock dataset`` and ``rovlock replay``/``report``)::

    {
      "rovlock_plan": 1,                      # the format's version
      "created": "2026-12-24T09:00:00Z",
      "operator": "ana",                      # "" when not given
      "trackers": ["csrt", "kcf"],            # plugins are trackers like the others
      "objects": ["s", "l"],
      "disturbances": ["no", "bubble", "with"],
      "repeats": 5,                           # runs wanted per cell
      "duration_s": 60.0,                     # a planned lock ends by itself after this
      "runs": {                               # the verdict card's choice, per recording
        "with-disturb-s-csrt.mcap": {"verdict": "keep", "ended": "planned",
                                     "marked": 8, "at": "2026-12-24T09:12:03Z"}
      }
    }

A cell is (disturbance, object, tracker); its runs are the recordings named for it in
the folder (``recorder.naming``).  The file is rewritten whole through
``recorder.files.StagedFiles`` (written beside it, then renamed over it): a crash of the
UI or the laptop leaves the old plan or the new one, never half of one.  A plan that
does not read as this format is a RecorderError naming the first thing wrong.
"""

from __future__ import annotations

import json
import math
import time
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from recorder.errors import RecorderError
from recorder.files import StagedFiles
from recorder.naming import DISTURBANCES, AcquisitionName, parse_name

PLAN_FILE = "rovlock-plan.json"
PLAN_VERSION = 1
VERDICTS = ("keep", "discard")
MAX_REPEATS = 999
_KEYS = {
    "rovlock_plan",
    "created",
    "operator",
    "trackers",
    "objects",
    "disturbances",
    "repeats",
    "duration_s",
    "runs",
}


def utc_now() -> str:
    return time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())


@dataclass(frozen=True)
class Plan:
    trackers: tuple[str, ...]
    objects: tuple[str, ...]
    disturbances: tuple[str, ...]
    repeats: int
    duration_s: float
    operator: str = ""
    created: str = ""
    #: file name -> {"verdict": keep|discard, "ended": ..., "marked": N, "at": ...}
    runs: dict[str, dict[str, Any]] = field(default_factory=dict)

    def __post_init__(self) -> None:
        _check(self)

    def cells(self) -> list[tuple[str, str, str]]:
        """(disturbance, object, tracker) in the plan's order: series, then object, then
        tracker (the order the next cell is chosen in)."""
        return [(d, o, t) for d in self.disturbances for o in self.objects for t in self.trackers]

    def has_cell(self, disturbance: str, object: str, tracker: str) -> bool:
        return (
            disturbance in self.disturbances and object in self.objects and tracker in self.trackers
        )

    def verdict(self, filename: str) -> str:
        """keep, discard, or "" (no card answered for it: a bench run, a crash)."""
        return str(self.runs.get(filename, {}).get("verdict", ""))

    def discarded(self, filename: str) -> bool:
        return self.verdict(filename) == "discard"

    def with_verdict(self, filename: str, verdict: str, **detail: Any) -> Plan:
        runs = dict(self.runs)
        runs[filename] = {"verdict": verdict, **detail, "at": utc_now()}
        return replace(self, runs=runs)

    def to_json(self) -> dict[str, Any]:
        return {
            "rovlock_plan": PLAN_VERSION,
            "created": self.created,
            "operator": self.operator,
            "trackers": list(self.trackers),
            "objects": list(self.objects),
            "disturbances": list(self.disturbances),
            "repeats": self.repeats,
            "duration_s": self.duration_s,
            "runs": self.runs,
        }


def _bad(msg: str) -> RecorderError:
    return RecorderError(f"plan: {msg}")


def _names(value: Any, what: str) -> tuple[str, ...]:
    if not isinstance(value, (list, tuple)) or not value:
        raise _bad(f"{what} must be a non-empty list")
    if not all(isinstance(v, str) and v for v in value):
        raise _bad(f"{what} must be names (text), got {value!r}")
    if len(set(value)) != len(value):
        raise _bad(f"{what} names one twice: {', '.join(value)}")
    return tuple(value)


def _check(plan: Plan) -> None:
    for d in _names(plan.disturbances, "disturbances"):
        if d not in DISTURBANCES:
            raise _bad(f"disturbance {d!r} is not one of {', '.join(DISTURBANCES)}")
    _names(plan.objects, "objects")
    _names(plan.trackers, "trackers")
    for o in plan.objects:
        for t in plan.trackers:
            try:
                AcquisitionName(plan.disturbances[0], o, t)
            except RecorderError as exc:
                raise _bad(str(exc)) from None
    r = plan.repeats
    if isinstance(r, bool) or not isinstance(r, int) or not 1 <= r <= MAX_REPEATS:
        raise _bad(f"repeats {r!r} must be a whole number in 1..{MAX_REPEATS}")
    dur = plan.duration_s
    if isinstance(dur, bool) or not isinstance(dur, (int, float)) or not math.isfinite(dur):
        raise _bad(f"duration_s {dur!r} must be a number of seconds")
    if not 0 < dur <= 3600:
        raise _bad(f"duration_s {dur!r} must be in (0, 3600]")
    if not isinstance(plan.operator, str) or not isinstance(plan.created, str):
        raise _bad("operator and created must be text")
    if not isinstance(plan.runs, dict):
        raise _bad("runs must be an object of file name -> verdict")
    for name, run in plan.runs.items():
        try:
            parse_name(name)
        except RecorderError as exc:
            raise _bad(f"runs: {exc}") from None
        if not isinstance(run, dict) or run.get("verdict") not in VERDICTS:
            raise _bad(f"runs: {name} needs a verdict, keep or discard")


def plan_path(folder: str | Path) -> Path:
    return Path(folder) / PLAN_FILE


def load_plan(folder: str | Path) -> Plan | None:
    """The plan of ``folder``; None when it has none; RecorderError when it is not one."""
    path = plan_path(folder)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        return None
    except (OSError, UnicodeDecodeError) as exc:
        msg = f"{path} cannot be read: {exc}"
        raise RecorderError(msg) from None
    try:
        data = json.loads(text)
    except ValueError as exc:
        msg = f"{path} is not JSON ({exc}); fix it or move it away"
        raise RecorderError(msg) from None
    try:
        return from_json(data)
    except RecorderError as exc:
        msg = f"{path}: {exc}"
        raise RecorderError(msg) from None


def from_json(data: Any) -> Plan:
    if not isinstance(data, dict):
        raise _bad("not a JSON object")
    version = data.get("rovlock_plan")
    if version != PLAN_VERSION:
        raise _bad(f"format version {version!r} is not one this rovlock reads ({PLAN_VERSION})")
    extra = sorted(set(data) - _KEYS)
    if extra:
        raise _bad(f"unknown field(s) {', '.join(extra)}")
    missing = sorted(k for k in _KEYS - {"operator", "created", "runs"} if k not in data)
    if missing:
        raise _bad(f"missing field(s) {', '.join(missing)}")
    try:
        return Plan(
            trackers=_names(data["trackers"], "trackers"),
            objects=_names(data["objects"], "objects"),
            disturbances=_names(data["disturbances"], "disturbances"),
            repeats=data["repeats"],
            duration_s=data["duration_s"],
            operator=data.get("operator", ""),
            created=data.get("created", ""),
            runs=data.get("runs", {}),
        )
    except TypeError as exc:
        raise _bad(str(exc)) from None


def save_plan(folder: str | Path, plan: Plan) -> Path:
    """Write the plan whole (staged beside it, then renamed over the old one)."""
    folder = Path(folder)
    with StagedFiles(folder, what=f"the plan in {folder}") as stage:
        stage.write_text(PLAN_FILE, json.dumps(plan.to_json(), indent=2) + "\n")
    return folder / PLAN_FILE


def create_plan(folder: str | Path, plan: Plan) -> Path:
    """A new plan in ``folder``: never over an existing one."""
    path = plan_path(folder)
    if path.exists():
        msg = f"{path} exists already: a folder holds one campaign, its plan is never overwritten"
        raise RecorderError(msg)
    return save_plan(folder, plan)


def set_verdict(folder: str | Path, filename: str, verdict: str, **detail: Any) -> Plan:
    """Record the card's keep/discard for ``filename`` (re-read first: the file is truth)."""
    if verdict not in VERDICTS:
        msg = f"verdict {verdict!r} is not keep or discard"
        raise RecorderError(msg)
    plan = load_plan(folder)
    if plan is None:
        msg = f"{folder} has no plan ({PLAN_FILE}): run rovlock plan init"
        raise RecorderError(msg)
    plan = plan.with_verdict(filename, verdict, **detail)
    save_plan(folder, plan)
    return plan


def discarded_files(folder: str | Path) -> set[str]:
    """The file names the plan of ``folder`` marks discarded (none without a plan; a plan
    that does not read is an error, as everywhere)."""
    plan = load_plan(folder)
    return {n for n, r in plan.runs.items() if r.get("verdict") == "discard"} if plan else set()
