"""The results folder of a replay, written once and read back by ``rovlock report``.

Layout of ``DIR``::

    summary.csv, summary.json   one row per recording x tracker (summary.json: a list
                                of objects, the same columns)
    replay.json                 how the results were made: pace, failure criterion,
                                trackers, recordings, notes, timing columns
    frames/*.parquet            per-frame results, one file per run
                                ({acquisition}.{tracker}.{pace}.parquet)
    table.md, table.tex         the paper's results table
    stats.csv, comparisons.csv  per cell intervals; paired tests (replay.report.stats_report)
    ranking.md                  the trackers ranked, significance at 5 % (replay.report.ranking)
    plots/{experiment}.png      box plots per experiment
    plots/{experiment}-intervals.png   medians and fail rates with their intervals
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import pandas as pd

from replay.errors import ReplayError
from replay.report.detector import write_detector
from replay.report.plots import safe_name, write_plots
from replay.report.ranking import write_ranking
from replay.report.stats_plots import write_interval_plots
from replay.report.stats_report import COMPARISON_COLUMNS, cell_stats, comparisons, metrics_of
from replay.report.tables import TIMING_COLUMNS, build_summary, validate_rows, write_tables

#: per-frame columns the report needs
PLOT_COLUMNS = ["experiment", "tracker", "processed", "position_error_px", "yaw_error_rad"]


def frames_path(out_dir: Path, acquisition: str, tracker: str, pace: str) -> Path:
    """``out_dir/frames/{acquisition}.{tracker}.{pace}.parquet``."""
    return out_dir / "frames" / f"{safe_name(acquisition)}.{tracker}.{pace}.parquet"


def write_frames(frames: pd.DataFrame, path: Path) -> Path:
    """Write per-frame rows as Parquet (via a temporary file, then renamed)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    frames.to_parquet(tmp, index=False)
    tmp.replace(path)
    return path


def _jsonable(value: Any) -> Any:
    if value is None or value is pd.NA:
        return None
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if hasattr(value, "item"):  # numpy scalars
        return _jsonable(value.item())
    return value


def write_summary(summary: pd.DataFrame, out_dir: Path, meta: dict[str, Any]) -> list[Path]:
    """Write summary.csv, summary.json (NaN as null) and replay.json (``meta``);
    returns [csv, json]."""
    out_dir.mkdir(parents=True, exist_ok=True)
    csv = out_dir / "summary.csv"
    js = out_dir / "summary.json"
    summary.to_csv(csv, index=False)
    rows = [{k: _jsonable(v) for k, v in row.items()} for row in summary.to_dict(orient="records")]
    js.write_text(json.dumps(rows, indent=1) + "\n", encoding="utf-8")
    meta = {**meta, "timing_columns": list(TIMING_COLUMNS)}
    (out_dir / "replay.json").write_text(json.dumps(meta, indent=1) + "\n", encoding="utf-8")
    return [csv, js]


def read_summary(out_dir: Path) -> pd.DataFrame:
    """The summary saved in ``out_dir`` (summary.json, else summary.csv), validated
    (``replay.report.tables.validate_rows``); ReplayError."""
    js = out_dir / "summary.json"
    csv = out_dir / "summary.csv"
    try:
        if js.is_file():
            rows = validate_rows(json.loads(js.read_text(encoding="utf-8")), str(js))
            return build_summary(rows)
        if csv.is_file():
            table = pd.read_csv(csv, keep_default_na=True)
            return build_summary(validate_rows(table.to_dict(orient="records"), str(csv)))
    except (OSError, ValueError) as exc:  # also bad JSON, bad UTF-8, a CSV pandas refuses
        msg = f"{out_dir}: cannot read the summary: {exc}"
        raise ReplayError(msg) from None
    msg = f"{out_dir}: no summary.json or summary.csv (not a replay results folder)"
    raise ReplayError(msg)


def read_frames(out_dir: Path, columns: list[str] | None = PLOT_COLUMNS) -> pd.DataFrame:
    """Every ``frames/*.parquet`` of ``out_dir`` concatenated (``columns`` only)."""
    files = sorted((out_dir / "frames").glob("*.parquet"))
    parts = []
    for f in files:
        try:
            parts.append(pd.read_parquet(f, columns=columns))
        except (OSError, ValueError) as exc:
            msg = f"{f}: unreadable per-frame results: {exc}"
            raise ReplayError(msg) from None
    if not parts:
        return pd.DataFrame(columns=columns or PLOT_COLUMNS)
    return pd.concat(parts, ignore_index=True)


def write_report(out_dir: Path, summary: pd.DataFrame, frames: pd.DataFrame) -> list[Path]:
    """table.md, table.tex, the box plots, and the statistics of the runs (stats.csv,
    comparisons.csv, ranking.md, interval plots: replay.report.stats_report); returns the paths."""
    md, tex = write_tables(summary, out_dir)
    return [md, tex, *write_plots(frames, summary, out_dir), *write_stats(out_dir, summary)]


def write_stats(out_dir: Path, summary: pd.DataFrame, *, plots: bool = True) -> list[Path]:
    """stats.csv, comparisons.csv, ranking.md and the interval plots; returns the paths.
    Only seeded figures: the same summary gives the same bytes (the plots aside)."""
    stats = cell_stats(summary) if len(summary) else pd.DataFrame()
    comp = comparisons(summary) if len(summary) else pd.DataFrame(columns=list(COMPARISON_COLUMNS))
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = [out_dir / "stats.csv", out_dir / "comparisons.csv"]
    stats.to_csv(paths[0], index=False)
    comp.to_csv(paths[1], index=False)
    paths.append(write_ranking(out_dir, summary, stats, comp))
    detector = write_detector(out_dir, summary)
    if detector is not None:
        paths.append(detector)
    if plots:
        paths += write_interval_plots(out_dir, stats, metrics_of(summary))
    return paths


def without_frames(out_dir: Path, summary: pd.DataFrame) -> list[str]:
    """The experiments with a run whose per-frame results are not in ``frames/*.parquet``
    (removed, or never copied): their box plots would show only some of their runs.  A
    run is known by its frames' ``acquisition``, ``tracker`` and ``pace``; a Parquet file
    without those columns (not written by replay or the bench) covers the runs of the
    experiments and trackers it holds."""
    import pyarrow.parquet as pq

    have: dict[tuple[str, str, str], int] = {}
    loose: set[tuple[str, str]] = set()
    ids = ["acquisition", "tracker", "pace"]
    for f in sorted((out_dir / "frames").glob("*.parquet")):
        try:
            names = set(pq.read_schema(f).names)
            if set(ids) <= names:
                runs = pd.read_parquet(f, columns=ids).drop_duplicates()
                for acq, trk, pace in runs.itertuples(index=False):
                    key = (str(acq), str(trk), str(pace))
                    have[key] = have.get(key, 0) + 1
            elif {"experiment", "tracker"} <= names:
                cells = pd.read_parquet(f, columns=["experiment", "tracker"]).drop_duplicates()
                loose.update((str(e), str(t)) for e, t in cells.itertuples(index=False))
        except (OSError, ValueError) as exc:
            msg = f"{f}: unreadable per-frame results: {exc}"
            raise ReplayError(msg) from None
    missing: set[str] = set()
    for row in summary.to_dict(orient="records"):
        exp, trk = str(row["experiment"]), str(row["tracker"])
        acq = row.get("acquisition")
        acq = str(acq) if isinstance(acq, str) and acq else Path(str(row["recording"])).stem
        key = (acq, trk, str(row["pace"]))
        if have.get(key, 0) > 0:
            have[key] -= 1
        elif (exp, trk) not in loose:
            missing.add(exp)
    return sorted(missing)


def rebuild_report(
    out_dir: Path,
    warn: list[str] | None = None,
    *,
    include_discarded: bool = False,
    left_out: list[str] | None = None,
) -> list[Path]:
    """``rovlock report DIR``: the table and plots again from the saved results, all read
    and checked before anything is written, and written all or nothing (a disk full
    leaves the earlier table and plots as they were).  Runs discarded on the campaign's
    verdict card are left out (their names appended to ``left_out``) unless
    ``include_discarded`` (replay/discarded.py).  An experiment with a run whose
    per-frame results are missing gets no box plot (its old one is removed, not kept as
    if rebuilt); ``warn`` gets a line saying so."""
    from recorder.files import StagedFiles
    from replay.discarded import drop_discarded

    if not out_dir.is_dir():
        msg = f"{out_dir}: no such folder"
        raise ReplayError(msg)
    summary = read_summary(out_dir)
    frames = read_frames(out_dir)
    if not include_discarded:
        summary, frames, gone = drop_discarded(out_dir, summary, frames)
        if left_out is not None:
            left_out.extend(gone)
    if lacking := without_frames(out_dir, summary):
        frames = frames[~frames["experiment"].astype(str).isin(lacking)]
        if warn is not None:
            warn.append(
                f"{out_dir}/frames: per-frame results missing for runs of "
                f"{', '.join(lacking)}: no box plot for {'it' if len(lacking) == 1 else 'them'}"
                " (the old one removed); the tables and statistics come from the summary"
            )
    with StagedFiles(out_dir, what=f"the report in {out_dir}/") as stage:
        stage.replaces = [p.relative_to(out_dir) for p in (out_dir / "plots").glob("*.png")]
        staged = write_report(stage.root, summary, frames)
    return [out_dir / p.relative_to(stage.root) for p in staged]
