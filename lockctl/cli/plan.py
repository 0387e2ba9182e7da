"""``rovlock plan init DIR ...`` and ``rovlock plan DIR [--json]``: the campaign of a pool day.

The plan file's format is recorder/plan.py's; where a campaign stands, recorder/campaign.py.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

EPILOG = """\
example:
  rovlock plan init pool/ --trackers all --objects s,l --disturbances no,bubble,with \\
      --repeats 5 --duration 60 --operator ana
  rovlock plan pool/            # the grid: runs done, failed, discarded, .part, missing, next
  rovlock plan pool/ --json
  rovlock live --out pool/      # the campaign screen (key n) runs the next cell
"""


def register(subparsers: Any) -> None:
    p = subparsers.add_parser(
        "plan",
        help="plan a campaign (init) or show where it stands",
        description=(
            "A campaign is a grid of cells (series, object, tracker), each to be run\n"
            "--repeats times for --duration seconds.  'plan init DIR' writes the plan file\n"
            "DIR/rovlock-plan.json (never over an existing one); 'plan DIR' shows each\n"
            "cell's runs with how they ended and their verdicts, the failed and discarded\n"
            "ones, .part files left by a crash, what is missing, and the next cell."
        ),
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("words", nargs="+", metavar="[init] DIR", help="init DIR, or DIR")
    p.add_argument("--trackers", help="(init) all (the seven), or names, e.g. csrt,kcf,truth")
    p.add_argument("--objects", default=None, help="(init) object codes [s,l]")
    p.add_argument("--disturbances", default=None, help="(init) series [no,bubble,with]")
    p.add_argument("--repeats", type=int, default=None, help="(init) runs per cell [1]")
    p.add_argument("--duration", type=float, default=None, help="(init) seconds per run [60]")
    p.add_argument("--operator", default=None, help="(init) who runs it")
    p.add_argument("--json", action="store_true", help="print the state as JSON")
    p.set_defaults(func=run)


def _list(text: str | None, default: str) -> list[str]:
    return [w.strip().lower() for w in (text or default).split(",") if w.strip()]


def check_trackers(names: tuple[str, ...] | list[str]) -> None:
    """Every tracker of a plan must be one rovlock can run (the seven, truth, a plugin)."""
    from lockctl.errors import LockctlError
    from lockctl.trackers.registry import choices, is_known

    for name in names:
        if name != "truth" and not is_known(name):
            msg = f"plan: unknown tracker {name!r}: one of {', '.join(choices(True))}"
            raise LockctlError(msg)


def open_campaign(folder: Path) -> Any:
    """The plan of ``folder`` checked (format and trackers); None without one."""
    from recorder.plan import load_plan

    plan = load_plan(folder)
    if plan is not None:
        check_trackers(plan.trackers)
    return plan


def run(args: argparse.Namespace) -> int:
    from lockctl.errors import LockctlError

    words = args.words
    init_opts = ("trackers", "objects", "disturbances", "repeats", "duration", "operator")
    if words[0] == "init":
        if len(words) != 2:
            msg = "usage: rovlock plan init DIR --trackers ... (one folder)"
            raise LockctlError(msg)
        return _init(Path(words[1]), args)
    if len(words) != 1:
        msg = f"one folder, or init DIR; got {' '.join(words)}"
        raise LockctlError(msg)
    given = [f"--{o}" for o in init_opts if getattr(args, o) is not None]
    if given:
        msg = f"{', '.join(given)} only with plan init (the plan is never changed here)"
        raise LockctlError(msg)
    return _show(Path(words[0]), as_json=args.json)


def _init(folder: Path, args: argparse.Namespace) -> int:
    from lockctl.errors import LockctlError
    from lockctl.trackers.opencv import TRACKER_NAMES
    from recorder.campaign import campaign_state
    from recorder.plan import Plan, create_plan, plan_path, utc_now

    if not args.trackers:
        msg = "plan init needs --trackers (all, or names)"
        raise LockctlError(msg)
    trackers: list[str] = []
    for t in _list(args.trackers, ""):
        trackers.extend(TRACKER_NAMES if t == "all" else [t])
    trackers = list(dict.fromkeys(trackers))
    check_trackers(trackers)
    plan = Plan(
        trackers=tuple(trackers),
        objects=tuple(_list(args.objects, "s,l")),
        disturbances=tuple(_list(args.disturbances, "no,bubble,with")),
        repeats=args.repeats if args.repeats is not None else 1,
        duration_s=float(args.duration if args.duration is not None else 60.0),
        operator=(args.operator or "").strip(),
        created=utc_now(),
    )
    if folder.exists() and not folder.is_dir():
        msg = f"{folder} exists and is not a folder"
        raise LockctlError(msg)
    if plan_path(folder).exists():
        msg = f"{plan_path(folder)} exists already: a folder holds one campaign (never overwritten)"
        raise LockctlError(msg)
    if folder.is_dir():
        outside = campaign_state(folder, plan).outside
        if outside:
            more = f" and {len(outside) - 1} more" if len(outside) > 1 else ""
            msg = (
                f"{folder} holds recordings of another plan ({outside[0]}{more} is no cell "
                "of this one): use a new folder, or plan those cells too"
            )
            raise LockctlError(msg)
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        msg = f"cannot create {folder}: {exc.strerror or exc}"
        raise LockctlError(msg) from None
    path = create_plan(folder, plan)
    cells = len(plan.cells())
    print(
        f"wrote {path}: {cells} cells x {plan.repeats} repeats = {cells * plan.repeats} runs "
        f"of {plan.duration_s:g} s; next: rovlock live --out {folder}"
    )
    return 0


def _show(folder: Path, *, as_json: bool) -> int:
    from lockctl.errors import LockctlError
    from recorder.campaign import campaign_state
    from recorder.plan import PLAN_FILE

    if not folder.is_dir():
        msg = f"{folder} is not a folder"
        raise LockctlError(msg)
    plan = open_campaign(folder)
    if plan is None:
        msg = f"{folder} has no {PLAN_FILE}: start one with rovlock plan init {folder} ..."
        raise LockctlError(msg)
    state = campaign_state(folder, plan)
    if as_json:
        print(json.dumps(state.to_json(), indent=2))
        return 0
    print(render(state, folder))
    return 0


def _run_text(run: Any) -> str:
    verdict = f" {run.verdict}" if run.verdict else ""
    return f"r{run.repeat} {run.ended}{verdict}"


def render(state: Any, folder: Path) -> str:
    doc = state.to_json()
    plan = state.plan
    who = f", operator {plan.operator}" if plan.operator else ""
    lines = [
        f"campaign {folder}: {doc['runs_done']} of {doc['runs_wanted']} runs done, "
        f"{plan.duration_s:g} s each{who}",
        f"{'cell':<34} {'done':>5} {'fail':>4} {'disc':>4} {'part':>4} {'miss':>4}  runs",
    ]
    for c in state.cells:
        runs = ", ".join(_run_text(r) for r in c.runs) or "-"
        lines.append(
            f"{c.name:<34} {len(c.of('done')):>2}/{c.wanted:<2} {len(c.of('failed')):>4} "
            f"{len(c.of('discarded')):>4} {len(c.parts):>4} {c.missing:>4}  {runs}"
        )
        for part in c.parts:
            lines.append(f"  {part}: cut short by a crash (rovlock recover {folder / part})")
    for name in state.outside:
        lines.append(f"  {name}: no cell of this plan (left out)")
    nxt = state.next
    lines.append(f"next: {nxt.name}" if nxt is not None else "complete: every cell has its runs")
    return "\n".join(lines)
