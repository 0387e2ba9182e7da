"""The plan of ``rovlock bench``: which runs, in which order, with what costs.

``plan(args)`` turns the command's options into the run specs (tracker x object x
disturbance x seed, in report order) and the cost model, every check done before anything
runs (a bad option, a cost missing, a recording that exists already); ``schedule(specs)``
orders them longest first for the workers.  replay/bench/cli.py runs them.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from lockctl.errors import LockctlError
from replay.errors import ReplayError

#: ties among the trackers that are busy on every frame, broken by the wall time measured
#: per run on this machine (docs/bench.md: MIL 135-275 s, CSRT 115-125 s, Boosting 46-130 s)
_SLOW_ORDER = ("mil", "csrt", "boosting")
_RENDER_MS = 6.0  # render + JPEG encode and decode of one frame (perf/perf_sim.py)


def _list(text: str, allowed: tuple[str, ...], what: str) -> list[str]:

    items = [t.strip() for t in text.split(",") if t.strip()]
    bad = [t for t in items if t not in allowed]
    if bad or not items:
        msg = f"unknown {what} {', '.join(bad) or repr(text)}: choose from {', '.join(allowed)}"
        raise ReplayError(msg)
    return list(dict.fromkeys(items))


def _trackers(text: str) -> tuple[list[str], dict[str, str]]:
    """The names of --trackers (built-ins, plugins' names, module:attribute) and, for
    the plugins, the spec a worker process imports them by."""
    from lockctl.trackers.opencv import ALL_TRACKERS
    from lockctl.trackers.registry import BUILTIN, choices, resolve

    items = [t.strip() for t in text.split(",") if t.strip()]
    names: list[str] = []
    spec_of: dict[str, str] = {}
    for item in items:
        if item in ALL_TRACKERS:
            names.append(item)
            continue
        try:
            src = resolve(item)
        except LockctlError as exc:
            msg = str(exc)
            if msg.startswith("unknown tracker"):
                msg = (
                    f"unknown tracker {item}: choose from {', '.join(choices(True))} or "
                    "module:attribute"
                )
            raise ReplayError(msg) from None
        names.append(src.name)
        if src.kind != BUILTIN:
            spec_of[src.name] = src.spec
    if not names:
        msg = f"unknown tracker {text!r}: choose from {', '.join(ALL_TRACKERS)}"
        raise ReplayError(msg)
    return list(dict.fromkeys(names)), spec_of


def _seeds(text: str) -> list[int]:
    from lockctl.trackers.opencv import MAX_SEED

    try:
        seeds = [int(s) for s in text.split(",") if s.strip()]
    except ValueError:
        seeds = []
    if not seeds or any(s < 0 for s in seeds) or len(set(seeds)) != len(seeds):
        msg = f"--seeds {text!r} must be distinct whole numbers >= 0, e.g. 0,1,2"
        raise ReplayError(msg)
    if big := [s for s in seeds if s > MAX_SEED]:
        msg = f"--seeds {big[0]} is too large: seeds go to OpenCV as a C int, from 0 to {MAX_SEED}"
        raise ReplayError(msg)
    return seeds


def _seeds_of(args: argparse.Namespace) -> list[int]:

    repeats = getattr(args, "repeats", None)
    if repeats is None:
        return _seeds(args.seeds if args.seeds is not None else "0")
    if args.seeds is not None:
        msg = "give --seeds or --repeats, not both"
        raise ReplayError(msg)
    if not 1 <= repeats <= 1000:
        msg = f"--repeats {repeats} must be from 1 to 1000"
        raise ReplayError(msg)
    return list(range(repeats))


def _costs(source: str, names: list[str], spec_of: dict[str, str]) -> dict[str, Any]:
    """The cost model of ``--costs`` (reference, measure or a costs.json), with a cost for
    every tracker of the plan: a plugin's is measured now (and kept in costs.json)."""
    from replay.bench.report import load_costs, measure_costs, reference_costs

    if source == "reference":
        costs = reference_costs()
    elif source == "measure":
        print("rovlock bench: measuring tracker costs on this machine ...", file=sys.stderr)
        costs = measure_costs(names)
    else:
        costs = load_costs(Path(source))
    plugins = [n for n in names if n in spec_of and n not in costs["costs_ms"]]
    if plugins:  # a plugin has no reference cost: measured now, kept in costs.json
        print(
            f"rovlock bench: measuring the cost of {', '.join(plugins)} on this machine ...",
            file=sys.stderr,
        )
        extra = measure_costs(plugins)
        costs = {
            **costs,
            "costs_ms": {**costs["costs_ms"], **extra["costs_ms"]},
            "measured": {**costs.get("measured", {}), **{n: extra["source"] for n in plugins}},
        }
    missing = [n for n in names if n not in costs["costs_ms"]]
    if missing:
        msg = f"the cost model has no cost for {', '.join(missing)}"
        raise ReplayError(msg)
    return costs


def plan(args: argparse.Namespace) -> tuple[list[Any], dict[str, Any]]:
    """The run specs in report order, and the cost model; checked before anything runs."""
    from lockctl.core.control import Gains
    from lockctl.trackers.opencv import ALL_TRACKERS
    from recorder.files import part_path_for
    from replay.bench.closed_loop import RunSpec
    from replay.options import check_parallel
    from replay.source import check_utf8_name

    names, spec_of = (
        (list(ALL_TRACKERS), {}) if args.trackers == "all" else _trackers(args.trackers)
    )
    objects = _list(args.objects, ("s", "l"), "object")
    disturbances = _list(args.disturbances, ("no", "bubble", "with"), "disturbance")
    seeds = _seeds_of(args)
    if not 1.0 <= args.duration <= 3600.0:
        msg = f"--duration {args.duration:g} must be from 1 to 3600 seconds"
        raise ReplayError(msg)
    check_parallel(args)
    gains = None
    if args.gains is not None:
        try:
            gains = Gains.load(args.gains).to_dict()
        except LockctlError as exc:
            raise ReplayError(str(exc)) from None
    out = Path(args.out)
    check_utf8_name(out, "the bench folder")  # before the costs are measured or anything run
    costs = _costs(args.costs, names, spec_of)
    specs = []
    for obj in objects:
        for dist in disturbances:
            for name in names:
                for i, seed in enumerate(seeds):
                    specs.append(
                        RunSpec(
                            tracker=name,
                            object=obj,
                            disturbance=dist,
                            seed=seed,
                            out_dir=str(out),
                            duration_s=float(args.duration),
                            repeat=i + 1,
                            cost_ms=float(costs["costs_ms"][name]),
                            overhead_ms=float(costs["overhead_ms"]),
                            mode=args.mode,
                            gains=gains,
                            severity=float(getattr(args, "severity", 1.0)),
                            tracker_spec=spec_of.get(name, ""),
                            policy=getattr(args, "policy", "stop"),
                        )
                    )
    parts = [part_path_for(s.path) for s in specs if part_path_for(s.path).exists()]
    if parts and not any(s.path.exists() for s in specs):
        more = f" and {len(parts) - 1} more" if len(parts) > 1 else ""
        msg = (
            f"{parts[0]}{more} is there: a bench into {out} was stopped during that run; "
            f"recover it (rovlock recover {parts[0]}) or delete it, then run again "
            "(never overwritten, nothing resumed)"
        )
        raise ReplayError(msg)
    taken = [s.path for s in specs if s.path.exists() or part_path_for(s.path).exists()]
    if taken:
        more = f" and {len(taken) - 1} more" if len(taken) > 1 else ""
        msg = (
            f"{taken[0]}{more} exist already; recordings are never overwritten "
            "(choose another --out)"
        )
        raise ReplayError(msg)
    return specs, costs


def expected_wall_s(spec: Any, fps: float = 30.0) -> float:
    """A rough wall time of one run, to schedule the longest first: every frame is rendered
    and encoded; the tracker is busy ``(cost + overhead) x fps`` of each second, at most
    all of it (a tracker slower than a frame period takes the next frame as it finishes)."""
    busy = min(1.0, (spec.cost_ms + spec.overhead_ms) * fps / 1000.0)
    return spec.duration_s * (fps * _RENDER_MS / 1000.0 + busy)


def schedule(specs: list[Any]) -> list[int]:
    """Indices of ``specs`` longest first, so that parallel workers finish together
    (longest processing time first: no long run is left to start last)."""

    def key(i: int) -> tuple[float, int, int]:
        s = specs[i]
        slow = _SLOW_ORDER.index(s.tracker) if s.tracker in _SLOW_ORDER else len(_SLOW_ORDER)
        return (-round(expected_wall_s(s), 1), slow, i)

    return sorted(range(len(specs)), key=key)
