"""``rovlock bench``: the paper's experiment, closed loop in the simulator, repeatable.

Each combination (tracker x object x disturbance x seed) locks the simulated BlueROV2
in lockstep virtual time (replay/bench/closed_loop.py), is recorded to
``DIR/<acquisition name>.mcap`` and reported like a replay (replay/bench/report.py).
This module is the command (options, running the plan, the report); replay/bench/plan.py
makes the plan.  See docs/bench.md.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import signal
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from lockctl.cli.options import add_gains
from replay.errors import ReplayError
from replay.options import add_parallel_options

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
  rovlock bench --trackers mosse,tld --objects s --disturbances no --policies stop,trust
"""

DEFAULT_OUT = "bench-results"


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
    p.add_argument(
        "--policies",
        metavar="P,...",
        help="run everything under each lost-track policy (stop, coast, trust) into "
        "DIR/policy-P/ and write policies.csv and policies.md side by side [off: stop]",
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
    add_gains(p)
    p.add_argument("--json", action="store_true", help="print the summary rows as JSON")
    p.set_defaults(func=run)


def _prepare(out: Path) -> None:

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


def _execute(
    specs: list[Any], jobs: int, engine: str = "local", scheduler: str | None = None
) -> tuple[list[Any], list[str]]:
    """Run every spec, longest first; results in plan order (None where a run failed) and
    the errors."""
    from replay.bench.closed_loop import run_closed_loop
    from replay.bench.plan import schedule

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
            line = verdict_line(outcome.row) + f", {outcome.wall['wall_s']:.1f} s"
        print(
            f"[{n}/{len(specs)} {time.perf_counter() - t0:.0f}s] {spec.name.filename}: {line}",
            file=sys.stderr,
            flush=True,
        )

    if engine == "dask":
        from replay.bench.dask_cluster import run_specs_dask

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

    ctx = mp.get_context("spawn")
    with ProcessPoolExecutor(max_workers=jobs, mp_context=ctx, initializer=_worker_init) as pool:
        # submitted longest first: the pool takes them in order (a FIFO queue)
        futures = {pool.submit(_run_in_worker, specs[i]): i for i in schedule(specs)}
        try:
            for fut in as_completed(futures):
                try:
                    done(futures[fut], fut.result())
                except Exception as exc:  # noqa: BLE001 - as above
                    done(futures[fut], error=exc)
        except KeyboardInterrupt:  # Ctrl-C, SIGTERM, SIGHUP: no new run starts, and the
            _interrupt_workers(pool)  # running ones stop as at Ctrl-C (their .part kept)
            pool.shutdown(wait=True, cancel_futures=True)
            raise
    return results, [failed[i] for i in sorted(failed)]


_STOPPING = False  # in a worker process: a stop signal came, no further run starts
_RUNNING = False  # in a worker process: a run is under way (a stop interrupts it)


def _worker_init() -> None:
    """A bench worker process stops as Ctrl-C stops the bench itself: SIGINT, SIGTERM and
    SIGHUP raise KeyboardInterrupt in the run (its file kept as ``.part``), also when the
    worker inherited SIGINT ignored (started in the background of a script)."""

    def stop(_signum: int, _frame: object) -> None:
        global _STOPPING
        if not _STOPPING:
            _STOPPING = True
            if _RUNNING:  # between runs (or still importing) the flag is enough
                raise KeyboardInterrupt

    for s in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
        signal.signal(s, stop)


def _run_in_worker(spec: Any) -> Any:
    from replay.bench.closed_loop import run_closed_loop

    global _RUNNING
    if _STOPPING:  # a run queued before the stop: not started
        raise KeyboardInterrupt
    _RUNNING = True
    try:
        return run_closed_loop(spec)
    finally:
        _RUNNING = False


def _interrupt_workers(pool: Any) -> None:
    """SIGTERM to the pool's worker processes (see ``_worker_init``): a SIGTERM or SIGHUP
    sent to rovlock alone does not reach them, a terminal's Ctrl-C does."""
    import os

    for proc in list(getattr(pool, "_processes", {}).values()):
        with contextlib.suppress(OSError, AttributeError, TypeError):
            if proc.is_alive():
                os.kill(proc.pid, signal.SIGTERM)


def verdict_line(row: dict[str, Any]) -> str:
    """A run's verdicts for people: the system's and the tracker's with their reasons,
    the stop and how the truth classes it (replay.verdict)."""

    def said(fail: bool, reason: str, frame: Any) -> str:
        return f"FAIL ({reason} at frame {frame})" if fail else "ok"

    system = said(row["fail"], row["fail_reason"], row["first_failed_frame"])
    tracker = said(row["tracker_fail"], row["tracker_fail_reason"], row["tracker_failed_frame"])
    stop = (
        f"stopped by {row['stop_reason']} at frame {row['stop_frame']} "
        f"(IoU {row['stop_iou']:.2f} with the truth: {row['stop_class']} stop)"
        if row["stopped"]
        else "not stopped"
    )
    missed = ", missed loss" if row["missed_loss"] else ""
    return (
        f"system {system}, tracker {tracker}; {stop}{missed}; AUC {row['success_auc']:.3f}, "
        f"{row['processed']} frames processed"
    )


def run(args: argparse.Namespace) -> int:
    if getattr(args, "policies", None):
        from replay.bench.policies import run_policies

        return run_policies(args, run)  # each policy is this run, in its own folder
    if getattr(args, "severities", None):
        from replay.report.robustness import run_severities

        return run_severities(args, run)  # each severity is this run, in its own folder
    from lockctl.cli.json_out import stdout_to_stderr
    from replay.bench.plan import plan

    with stdout_to_stderr(args.json):  # a plugin's print must not break --json
        specs, costs = plan(args)  # every bad option refused before anything is written
        status, good, text = _bench(args, specs, costs)
    if args.json:
        print(_rows_json(good))
    else:
        print(text, end="")
    return status


def _bench(
    args: argparse.Namespace, specs: list[Any], costs: dict[str, Any]
) -> tuple[int, list[Any], str]:
    """Run the plan and write the report: (status, the good results, the text to print)."""
    from lockctl.metadata import json_safe
    from replay.bench.report import write_bench_report
    from replay.bench.rows import PACE
    from replay.report.results import frames_path, write_frames

    out = Path(args.out)
    _prepare(out)
    (out / "costs.json").write_text(json.dumps(costs, indent=1) + "\n", encoding="utf-8")
    t0 = time.perf_counter()
    results, errors = _execute(
        specs, args.jobs, getattr(args, "engine", "local"), getattr(args, "scheduler", None)
    )
    with deferred_stop():  # the report is written whole: a signal now stops after it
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
            "policy": specs[0].policy,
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
    text = (out / "table.md").read_text(encoding="utf-8") + (
        f"\n{len(good)} runs recorded in {out}/ ({wall['total_wall_s']:.0f} s wall; "
        f"timings in {out / 'wall.json'}){index_note}\n"
    )
    for e in errors:
        print(f"rovlock bench: error: {e}", file=sys.stderr)
    return (1 if errors else 0), good, text


@contextlib.contextmanager
def deferred_stop() -> Iterator[None]:
    """SIGINT, SIGTERM and SIGHUP wait until the block is done (the report is never left
    half-written); then the first one stops the command as it would have (128 + n)."""
    from lockctl.cli.main import Stopped

    sigs = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)
    caught: list[int] = []
    old = {s: signal.signal(s, lambda n, _f: caught.append(n)) for s in sigs}
    try:
        yield
    finally:
        for s, handler in old.items():
            signal.signal(s, handler)
    if caught:
        print("rovlock bench: stopping: the report was completed first", file=sys.stderr)
        if caught[0] == signal.SIGINT:
            raise KeyboardInterrupt
        raise Stopped(caught[0])


def _index(out: Path) -> str:
    """Make DIR a dataset (manifest + datasheet), so ``rovlock dataset check DIR`` passes."""
    from replay.dataset.index import index_dataset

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
