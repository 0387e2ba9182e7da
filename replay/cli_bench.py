"""``rovlock bench``: the paper's experiment, closed loop in the simulator, repeatable.

Each combination (tracker x object x disturbance x seed) locks the simulated BlueROV2
in lockstep virtual time (replay/closedloop.py), is recorded to
``DIR/<acquisition name>.mcap`` and reported like a replay (replay/bench_report.py).
See docs/bench.md.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from typing import Any

from replay.cli import add_parallel_options

EPILOG = """\
Each tracker update is charged a compute cost in virtual time (--costs), so a slow
tracker sees as few frames as it would live. Same seeds and costs: the same table.md.

example:
  rovlock bench --out bench-results/
  rovlock bench --trackers csrt,kcf --objects s --disturbances with --duration 30 --jobs 2
  rovlock bench --costs measure --out bench-here/   # calibrate the costs on this machine
  rovlock bench --trackers csrt,kcf --repeats 6 --duration 20 --jobs 2 --out rep/
      # stats.csv (intervals), comparisons.csv (paired tests), ranking.md
  rovlock bench --trackers kcf,csrt --disturbances bubble --severities 0.25,0.5,1 --out rob/
"""

DEFAULT_OUT = "bench-results"
#: ties among the trackers that are busy on every frame, broken by the wall time measured
#: per run on this machine (docs/bench.md: MIL 135-275 s, CSRT 115-125 s, Boosting 46-130 s)
_SLOW_ORDER = ("mil", "csrt", "boosting")
_RENDER_MS = 6.0  # render + JPEG encode and decode of one frame (perf/perf_sim.py)


def register(subparsers: Any) -> None:
    p = subparsers.add_parser(
        "bench",
        help="run the paper's experiment closed loop in the simulator and report",
        description="Lock the simulated BlueROV2 with each tracker on each object under each "
        "disturbance series, in lockstep virtual time; record every run as a dataset in the "
        "paper's naming scheme and report the paper's table, the simulator's true errors and "
        "each tracker's processed fps. The truth oracle runs as an extra row.",
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument(
        "--trackers",
        default="all",
        help="all (the seven and truth) or names, e.g. csrt,kcf,truth [all]",
    )
    p.add_argument("--objects", default="s,l", help="s (structure), l (ladder) [s,l]")
    p.add_argument(
        "--disturbances", default="no,bubble,with", help="no, bubble, with [no,bubble,with]"
    )
    p.add_argument(
        "--duration", type=float, default=60.0, metavar="S", help="virtual seconds per run [60]"
    )
    p.add_argument(
        "--seeds",
        default=None,
        metavar="N,...",
        help="simulator (and tracker) seeds; the i-th seed is repeat -r(i+1) [0]",
    )
    p.add_argument(
        "--repeats",
        type=int,
        default=None,
        metavar="N",
        help="N repeats: seeds 0..N-1 (instead of --seeds)",
    )
    p.add_argument(
        "--severities",
        metavar="S,...",
        help="run everything at each disturbance severity in (0, 1] (1 = the "
        "paper's protocol) into DIR/severity-S/, and write robustness.csv and "
        "robustness.png [off: severity 1]",
    )
    add_parallel_options(
        p,
        jobs_default=1,
        jobs_help="parallel processes, or the local Dask cluster's workers [1]",
        engine_help="local processes, or one Dask task per run [local]",
        scheduler_note="; --out must be on storage the workers share",
    )
    p.add_argument(
        "--out",
        default=DEFAULT_OUT,
        metavar="DIR",
        help=f"folder for recordings and report [{DEFAULT_OUT}]",
    )
    p.add_argument(
        "--costs",
        default="reference",
        metavar="reference|measure|FILE",
        help="compute cost per update: the reference table, measured here now, "
        "or a costs.json of an earlier bench [reference]",
    )
    p.add_argument(
        "--mode",
        default="MANUAL",
        choices=("MANUAL", "STABILIZE", "ALT_HOLD"),
        help="ArduSub mode while locking [MANUAL: the PI loops do all four axes]",
    )
    p.add_argument("--gains", type=Path, metavar="FILE", help="PI gains JSON [DEFAULT_GAINS]")
    p.add_argument("--json", action="store_true", help="print the summary rows as JSON")
    p.set_defaults(func=run)


def _list(text: str, allowed: tuple[str, ...], what: str) -> list[str]:
    from replay.errors import ReplayError

    items = [t.strip() for t in text.split(",") if t.strip()]
    bad = [t for t in items if t not in allowed]
    if bad or not items:
        msg = f"unknown {what} {', '.join(bad) or repr(text)}: choose from {', '.join(allowed)}"
        raise ReplayError(msg)
    return list(dict.fromkeys(items))


def _trackers(text: str) -> tuple[list[str], dict[str, str]]:
    """The names of --trackers (built-ins, plugins' names, module:attribute) and, for
    the plugins, the spec a worker process imports them by."""
    from lockctl.errors import LockctlError
    from lockctl.tracker_registry import BUILTIN, choices, resolve
    from lockctl.trackers import ALL_TRACKERS
    from replay.errors import ReplayError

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
    from replay.errors import ReplayError

    try:
        seeds = [int(s) for s in text.split(",") if s.strip()]
    except ValueError:
        seeds = []
    if not seeds or any(s < 0 for s in seeds) or len(set(seeds)) != len(seeds):
        msg = f"--seeds {text!r} must be distinct whole numbers >= 0, e.g. 0,1,2"
        raise ReplayError(msg)
    return seeds


def _seeds_of(args: argparse.Namespace) -> list[int]:
    from replay.errors import ReplayError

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


def plan(args: argparse.Namespace) -> tuple[list[Any], dict[str, Any]]:
    """The run specs in report order, and the cost model; checked before anything runs."""
    from lockctl.control import Gains
    from lockctl.errors import LockctlError
    from lockctl.trackers import ALL_TRACKERS
    from recorder.files import part_path_for
    from replay.bench_report import load_costs, measure_costs, reference_costs
    from replay.cli import check_parallel
    from replay.closedloop import RunSpec
    from replay.errors import ReplayError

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
    if args.costs == "reference":
        costs = reference_costs()
    elif args.costs == "measure":
        print("rovlock bench: measuring tracker costs on this machine ...", file=sys.stderr)
        costs = measure_costs(names)
    else:
        costs = load_costs(Path(args.costs))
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
    out = Path(args.out)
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
                        )
                    )
    taken = [s.path for s in specs if s.path.exists() or part_path_for(s.path).exists()]
    if taken:
        more = f" and {len(taken) - 1} more" if len(taken) > 1 else ""
        msg = (
            f"{taken[0]}{more} exist already; recordings are never overwritten "
            "(choose another --out)"
        )
        raise ReplayError(msg)
    return specs, costs


def _prepare(out: Path) -> None:
    from replay.errors import ReplayError

    if out.exists() and not out.is_dir():
        msg = f"{out}: exists and is not a folder"
        raise ReplayError(msg)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        msg = f"cannot create {out}: {exc.strerror or exc}"
        raise ReplayError(msg) from None
    # derived files of an earlier bench would mix into this report (never a recording)
    for old in [*(out / "frames").glob("*.parquet"), *(out / "plots").glob("*.png")]:
        old.unlink()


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


def _execute(
    specs: list[Any], jobs: int, engine: str = "local", scheduler: str | None = None
) -> tuple[list[Any], list[str]]:
    """Run every spec, longest first; results in plan order (None where a run failed) and
    the errors."""
    from replay.closedloop import run_closed_loop

    results: list[Any] = [None] * len(specs)
    failed: dict[int, str] = {}  # reported in plan order, whichever finished first
    t0 = time.perf_counter()

    def done(i: int, outcome: Any = None, error: BaseException | None = None) -> None:
        spec = specs[i]
        if results[i] is not None or i in failed:  # once per run, whatever an engine does
            return
        n = sum(r is not None for r in results) + len(failed) + 1
        if error is not None:
            failed[i] = f"{spec.name.filename}: {error}"
            line = f"ERROR {error}"
        else:
            results[i] = outcome
            row = outcome.row
            line = (
                f"FAIL ({row['fail_reason']} at frame {row['first_failed_frame']})"
                if row["fail"]
                else "ok"
            )
            line += f", {row['processed']} frames processed, {outcome.wall['wall_s']:.1f} s"
        print(
            f"[{n}/{len(specs)} {time.perf_counter() - t0:.0f}s] {spec.name.filename}: {line}",
            file=sys.stderr,
            flush=True,
        )

    if engine == "dask":
        from replay.bench_dask import run_specs_dask

        run_specs_dask(specs, schedule(specs), scheduler=scheduler, workers=jobs, done=done)
        return results, [failed[i] for i in sorted(failed)]
    if jobs == 1 or len(specs) == 1:
        for i, spec in enumerate(specs):  # in plan order: nothing to balance
            try:
                done(i, run_closed_loop(spec))
            except Exception as exc:  # noqa: BLE001 - one bad run must not lose the others
                done(i, error=exc)
        return results, [failed[i] for i in sorted(failed)]
    import multiprocessing as mp
    from concurrent.futures import ProcessPoolExecutor, as_completed

    with ProcessPoolExecutor(max_workers=jobs, mp_context=mp.get_context("spawn")) as pool:
        # submitted longest first: the pool takes them in order (a FIFO queue)
        futures = {pool.submit(run_closed_loop, specs[i]): i for i in schedule(specs)}
        for fut in as_completed(futures):
            try:
                done(futures[fut], fut.result())
            except Exception as exc:  # noqa: BLE001 - as above
                done(futures[fut], error=exc)
    return results, [failed[i] for i in sorted(failed)]


def run(args: argparse.Namespace) -> int:
    if getattr(args, "severities", None):
        from replay.robustness import run_severities

        return run_severities(args, run)  # each severity is this run, in its own folder
    from lockctl.metadata import json_safe
    from replay.bench_report import write_bench_report
    from replay.bench_rows import PACE
    from replay.results import frames_path, write_frames

    specs, costs = plan(args)
    out = Path(args.out)
    _prepare(out)
    (out / "costs.json").write_text(json.dumps(costs, indent=1) + "\n", encoding="utf-8")
    t0 = time.perf_counter()
    results, errors = _execute(
        specs, args.jobs, getattr(args, "engine", "local"), getattr(args, "scheduler", None)
    )
    good = [r for r in results if r is not None]
    for spec, r in zip(specs, results, strict=True):
        if r is not None:
            write_frames(r.frames, frames_path(out, spec.name.stem, spec.tracker, PACE))
    meta = {
        "kind": "bench",
        "pace": PACE,
        "trackers": sorted({s.tracker for s in specs}),
        "objects": args.objects,
        "disturbances": args.disturbances,
        "seeds": ",".join(str(s) for s in dict.fromkeys(s.seed for s in specs)),
        "duration_s": args.duration,
        "mode": args.mode,
        "costs": costs,
        "severity": float(getattr(args, "severity", 1.0)),
        "gains": specs[0].gains,
        "criterion": json_safe(specs[0].criterion.to_dict()),
        "recordings": [s.name.filename for s, r in zip(specs, results, strict=True) if r],
        "errors": errors,
    }
    write_bench_report(out, [r.row for r in good], [r.frames for r in good], meta)
    index_note = _index(out)
    wall = {
        "jobs": args.jobs,
        "engine": getattr(args, "engine", "local"),
        "scheduler": getattr(args, "scheduler", None),
        "total_wall_s": round(time.perf_counter() - t0, 1),
        "runs": [r.wall for r in good],
    }
    (out / "wall.json").write_text(json.dumps(wall, indent=1) + "\n", encoding="utf-8")
    if args.json:
        print(_rows_json(good))
    else:
        print((out / "table.md").read_text(encoding="utf-8"), end="")
        print(
            f"\n{len(good)} runs recorded in {out}/ ({wall['total_wall_s']:.0f} s wall; "
            f"timings in {out / 'wall.json'}){index_note}"
        )
    for e in errors:
        print(f"rovlock bench: error: {e}", file=sys.stderr)
    return 1 if errors else 0


def _index(out: Path) -> str:
    """Make DIR a dataset (manifest + datasheet), so ``rovlock dataset check DIR`` passes."""
    from replay.dataset import index_dataset
    from replay.errors import ReplayError

    try:
        index_dataset(out)
    except ReplayError as exc:
        print(f"rovlock bench: warning: dataset index not written: {exc}", file=sys.stderr)
        return ""
    return "; indexed as a dataset (manifest.json, README.md)"


def _rows_json(results: list[Any]) -> str:
    import math

    def clean(v: Any) -> Any:
        if isinstance(v, float) and not math.isfinite(v):
            return None
        return v

    return json.dumps([{k: clean(v) for k, v in r.row.items()} for r in results], indent=1)
