"""``rovlock replay`` and ``rovlock report``: re-run trackers on recordings, report like the paper.

See docs/replay.md for what the outputs mean.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path
from typing import Any

from lockctl.errors import LockctlError
from recorder.errors import RovlockError
from recorder.naming import IMPORTED
from replay.errors import ReplayError
from replay.options import add_parallel_options, check_parallel

REPLAY_EPILOG = """\
The failure criterion (FAIL) is documented in replay/criterion.py and docs/replay.md.

example:
  rovlock replay recordings/ --trackers all --pace recorded --jobs 2 --out results/
  rovlock replay no-disturb-s-csrt.mcap --trackers csrt,kcf --pace realtime
  rovlock replay recordings/ --engine dask --scheduler tcp://10.0.0.5:8786 --out results/
"""

REPORT_EPILOG = """\
example:
  rovlock report results/
"""

DEFAULT_OUT = "replay-results"


def register(subparsers: Any) -> None:
    """Add ``replay`` and ``report`` (idempotent: COMMANDS names this module twice)."""
    if "replay" not in subparsers.choices:
        p = subparsers.add_parser(
            "replay",
            help="re-run trackers on recordings and report like the paper",
            description="Re-run one or more trackers on recorded lock sessions, each lock\n"
            "segment from its recorded reference box, on the frames decoded as live; write\n"
            "per-frame Parquet, summary.csv/json, the paper's table and box plots.",
            epilog=REPLAY_EPILOG,
            formatter_class=argparse.RawDescriptionHelpFormatter,
        )
        p.add_argument("paths", nargs="+", metavar="PATH", help="recording files or folders")
        p.add_argument(
            "--trackers",
            default="all",
            help="all (the seven), recorded (each file's own), or names, e.g. "
            "csrt,kcf (truth: the simulator's oracle; a plugin's name or "
            "module:attribute, see rovlock trackers) [all]",
        )
        p.add_argument(
            "--tracker-param",
            action="append",
            default=[],
            metavar="KEY=VALUE",
            help="a parameter of each tracker named in --trackers (not recorded: "
            "it keeps the recorded ones); repeatable, VALUE as JSON [none]",
        )
        p.add_argument(
            "--tracker-deadline",
            type=float,
            default=None,
            metavar="S",
            help="seconds each tracker update may take; a later one is the run's FAIL "
            "'timeout' (a plugin's worker process is killed) [the recorded one, else 1]",
        )
        p.add_argument(
            "--pace",
            default="recorded",
            choices=("recorded", "every", "realtime"),
            help="frames processed: as live, every frame, or as the tracker's "
            "measured speed allows [recorded]",
        )
        add_parallel_options(
            p,
            jobs_default=os.cpu_count() or 1,
            jobs_help="parallel jobs (processes or Dask workers) [CPU count]",
            engine_help="local process pool, or a Dask distributed cluster [local]",
        )
        p.add_argument(
            "--out", default=DEFAULT_OUT, metavar="DIR", help=f"results folder [{DEFAULT_OUT}]"
        )
        p.add_argument(
            "--reinit",
            action="store_true",
            help="VOT-style: re-initialise after a failure and count failures",
        )
        p.add_argument(
            "--error-bound",
            type=float,
            default=None,
            metavar="F",
            help="FAIL when the position error stays above F x frame diagonal [0.25]",
        )
        p.add_argument(
            "--hold",
            type=float,
            default=None,
            metavar="S",
            help="... for longer than S seconds of recorded time [3]",
        )
        p.add_argument("--no-progress", action="store_true", help="no progress bar")
        p.add_argument(
            "--results-format",
            choices=("got10k", "otb"),
            default=None,
            help="also write each run's boxes and times in the GOT-10k toolkit's results "
            "layout, under OUT/results/ (replay/export/toolkit_results.py) [none]",
        )
        add_discarded_option(p)
        p.set_defaults(func=run_replay)
    if "report" not in subparsers.choices:
        r = subparsers.add_parser(
            "report",
            help="rebuild the table and box plots of a replay results folder",
            description="Rebuild table.md, table.tex, plots/*.png, stats.csv, comparisons.csv\n"
            "and ranking.md from the summary and per-frame results that rovlock replay (or\n"
            "rovlock bench) saved in DIR.",
            epilog=REPORT_EPILOG,
            formatter_class=argparse.RawDescriptionHelpFormatter,
        )
        r.add_argument("dir", metavar="DIR", help="a folder written by rovlock replay")
        add_discarded_option(r)
        r.set_defaults(func=run_report)


def add_discarded_option(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--include-discarded",
        action="store_true",
        help="also the runs discarded on a campaign's verdict card (left out by default)",
    )


def _trackers(text: str) -> list[str]:
    from lockctl.trackers.opencv import TRACKER_NAMES
    from lockctl.trackers.registry import choices, resolve

    # module:attribute keeps its case; names are lowercase
    names = [t.strip() if ":" in t else t.strip().lower() for t in text.split(",") if t.strip()]
    if not names:
        msg = "--trackers is empty"
        raise ReplayError(msg)
    out: list[str] = []
    for n in names:
        if n == "all":
            out.extend(TRACKER_NAMES)
        elif n in ("recorded", "truth"):
            out.append(n)
        else:
            try:
                resolve(n)  # a plugin that does not load is named here, before any job
            except LockctlError as exc:
                msg = str(exc)
                if msg.startswith("unknown tracker"):
                    msg = (
                        f"unknown tracker {n!r}: choose all, recorded, module:attribute or "
                        f"from {', '.join(choices(True))}"
                    )
                raise ReplayError(msg) from None
            out.append(n)
    return list(dict.fromkeys(out))


def _plan(args: argparse.Namespace, warn: list[str]) -> tuple[list[Any], list[Any]]:
    """(jobs, logs) for the paths and trackers; bad files named explicitly are errors."""
    from lockctl.trackers.isolation import check_deadline
    from lockctl.trackers.registry import parse_params, recorded_spec
    from replay.criterion import FailCriterion
    from replay.runner import NO_RECORDED_TRACKER, Job
    from replay.source import check_utf8_name, find_recordings, load_session_cached

    trackers = _trackers(args.trackers)
    try:
        given = tuple(sorted(parse_params(getattr(args, "tracker_param", None)).items()))
        deadline = getattr(args, "tracker_deadline", None)
        deadline = check_deadline(deadline) if deadline is not None else None
    except LockctlError as exc:
        raise ReplayError(str(exc)) from None
    files, notes = find_recordings(args.paths)
    warn.extend(notes)
    for f in files:  # the results name them in UTF-8 text (summary, Parquet, replay.json)
        check_utf8_name(f, "the recording")
    explicit = {Path(p).resolve() for p in args.paths if Path(p).is_file()}
    if not getattr(args, "include_discarded", False):  # named files: the user asked for them
        from replay.discarded import split_discarded

        _, thrown = split_discarded(f for f in files if f.resolve() not in explicit)
        for f in thrown:
            warn.append(f"{f.name} left out: discarded on its verdict card (--include-discarded)")
        files = [f for f in files if f not in thrown]
    crit = FailCriterion(reinit=bool(args.reinit))
    if args.error_bound is not None or args.hold is not None:
        kw = {"error_bound": args.error_bound, "hold_s": args.hold}
        crit = FailCriterion(**{**crit.to_dict(), **{k: v for k, v in kw.items() if v is not None}})
        if not (crit.error_bound > 0 and crit.hold_s >= 0):
            msg = "--error-bound must be > 0 and --hold >= 0"
            raise ReplayError(msg)
    jobs, logs = [], []
    for f in files:
        try:
            log = load_session_cached(f)
        except RovlockError as exc:  # ReplayError, or DamagedError
            if f.resolve() in explicit:
                raise
            warn.append(f"skipped {f.name}: {exc}")
            continue
        logs.append(log)
        for note in log.notes:
            warn.append(f"{f.name}: {note}")
        for t in trackers:
            name = log.recorded_tracker if t == "recorded" else t
            if t == "recorded" and name == IMPORTED:
                warn.append(f"{f.name}: {NO_RECORDED_TRACKER}")
                continue
            if t == "recorded" and name != "truth":  # a plugin travels as its spec
                name = recorded_spec(log.metadata.get("tracker"), name)
            if name == "truth" and not log.truth:
                warn.append(f"{f.name}: no /sim/truth, tracker truth left out")
                continue
            if not name:
                warn.append(f"{f.name}: no recorded tracker named in the file")
                continue
            job = Job(str(f), name, args.pace, crit, () if t == "recorded" else given, deadline)
            if job not in jobs:
                jobs.append(job)
    if not jobs:
        msg = "nothing to replay: " + ("; ".join(warn) if warn else "no recordings")
        raise ReplayError(msg)
    return jobs, logs


def _prepare_out(out: Path) -> None:
    from replay.source import check_utf8_name

    check_utf8_name(out, "the results folder")  # replay.json and the report name it
    if out.exists() and not out.is_dir():
        msg = f"{out}: exists and is not a folder"
        raise ReplayError(msg)
    try:
        out.mkdir(parents=True, exist_ok=True)
        (out / "frames").mkdir(exist_ok=True)
    except OSError as exc:
        msg = f"cannot create {out}: {exc.strerror or exc}"
        raise ReplayError(msg) from None


def _old_results(out: Path) -> list[Path]:
    """Results of an earlier replay into the same folder would mix into the report: they
    are replaced by the new ones (only our own derived files, never a recording)."""
    old = [*(out / "frames").glob("*.parquet"), *(out / "plots").glob("*.png")]
    return [p.relative_to(out) for p in old]


def run_replay(args: argparse.Namespace) -> int:
    from recorder.files import StagedFiles
    from replay.executors import JobFailure, run_jobs

    t0 = time.monotonic()
    warn: list[str] = []
    check_parallel(args)  # before any recording is read
    jobs, logs = _plan(args, warn)
    out = Path(args.out)
    _prepare_out(out)
    for w in warn:
        print(f"rovlock replay: note: {w}", file=sys.stderr)
    sizes = {str(log.path): log.frames for log in logs}
    outcomes = run_jobs(
        jobs,
        workers=args.jobs,
        engine=args.engine,
        scheduler=args.scheduler,
        progress=not args.no_progress,
        frames=[sizes.get(j.path, 1) for j in jobs],
    )
    failed = [r for r in outcomes if isinstance(r, JobFailure)]
    for res in failed:
        print(
            f"rovlock replay: {Path(res.job.path).name} {res.job.tracker}: {res.message}",
            file=sys.stderr,
        )
    done = [r for r in outcomes if not isinstance(r, JobFailure)]
    if not done:
        msg = "every replay job failed (see above)"
        raise ReplayError(msg)
    # all results written beside the folder first, then renamed into it: a disk full or a
    # signal half-way leaves the earlier results as they were and no half-written file
    with StagedFiles(out, what=f"the results in {out}/") as stage:
        stage.replaces = _old_results(out)
        summary = _write_results(stage.root, done, _meta(args, jobs, logs, warn, failed))
        fmt = getattr(args, "results_format", None)
        if fmt:  # the toolkits' layout (rovlock replay --results-format)
            from replay.export.toolkit_results import old_results, write_results

            stage.replaces += old_results(out)
            ok = [(j.path, r) for j, r in zip(jobs, outcomes, strict=True)]
            runs = [(path, r) for path, r in ok if not isinstance(r, JobFailure)]
            write_results(stage.root, runs, fmt)
    print((out / "table.md").read_text(encoding="utf-8"))
    names = ("summary.csv", "summary.json", "table.md", "table.tex")
    written = [out / n for n in names] + [p for p in stage.written if p.parent.name == "plots"]
    fails = int(summary["fail"].astype(bool).sum())
    print(
        f"replayed {len(done)} run(s) of {len(logs)} recording(s) at pace {args.pace} in "
        f"{time.monotonic() - t0:.1f} s, {fails} FAIL; results in {out}/ "
        f"({', '.join(p.name for p in written[:6])}{', ...' if len(written) > 6 else ''}, "
        "frames/*.parquet)"
    )
    return 1 if failed else 0


def _write_results(root: Path, done: list[Any], meta: dict[str, Any]) -> Any:
    """Per-frame Parquet, the summary and the report of the runs ``done`` under ``root``."""
    import pandas as pd

    from replay.report import results
    from replay.report.tables import build_summary

    rows, frames, used = [], [], set()
    for res in done:
        row = res.row
        path = results.frames_path(root, row["acquisition"], row["tracker"], row["pace"])
        n = 2
        while path in used:  # same acquisition name from two folders
            path = results.frames_path(
                root, f"{row['acquisition']}~{n}", row["tracker"], row["pace"]
            )
            n += 1
        used.add(path)
        results.write_frames(res.frames, path)
        rows.append(row)
        frames.append(res.frames[[c for c in results.PLOT_COLUMNS if c in res.frames]])
    summary = build_summary(rows)
    results.write_summary(summary, root, meta)
    results.write_report(root, summary, pd.concat(frames, ignore_index=True))
    return summary


def _meta(
    args: argparse.Namespace, jobs: list[Any], logs: list[Any], warn: list[str], failed: list[Any]
) -> dict[str, Any]:
    import cv2

    from lockctl import __version__

    return {
        "rovlock": __version__,
        "opencv": cv2.__version__,
        "created_ns": time.time_ns(),
        "pace": args.pace,
        "trackers": sorted({j.tracker for j in jobs}),
        "tracker_params": dict(next((j.params for j in jobs if j.params), ())),
        "engine": args.engine,
        "jobs": args.jobs,
        "scheduler": args.scheduler,
        "criterion": jobs[0].criterion.to_dict() if jobs else {},
        "recordings": [str(log.path) for log in logs],
        "notes": warn,
        "failed_jobs": [
            {"recording": j.job.path, "tracker": j.job.tracker, "error": j.message} for j in failed
        ],
    }


def run_report(args: argparse.Namespace) -> int:
    from replay.report.results import rebuild_report

    out = Path(args.dir)
    warn: list[str] = []
    left_out: list[str] = []
    written = rebuild_report(out, warn, include_discarded=args.include_discarded, left_out=left_out)
    for name in left_out:
        print(
            f"rovlock report: note: {name} left out: discarded on its verdict card "
            "(--include-discarded)",
            file=sys.stderr,
        )
    print((out / "table.md").read_text(encoding="utf-8"))
    print(f"rebuilt {', '.join(str(p) for p in written)}")
    for line in warn:
        print(f"rovlock report: warning: {line}", file=sys.stderr)
    return 0
