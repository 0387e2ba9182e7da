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
from replay.report.plots import safe_name, write_plots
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
    from replay.report.stats_report import write_stats

    md, tex = write_tables(summary, out_dir)
    return [md, tex, *write_plots(frames, summary, out_dir), *write_stats(out_dir, summary)]


def rebuild_report(
    out_dir: Path, *, include_discarded: bool = False, left_out: list[str] | None = None
) -> list[Path]:
    """``rovlock report DIR``: the table and plots again from the saved results, all read
    and checked before anything is written, and written all or nothing (a disk full
    leaves the earlier table and plots as they were).  Runs discarded on the campaign's
    verdict card are left out (their names appended to ``left_out``) unless
    ``include_discarded`` (replay/discarded.py)."""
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
    with StagedFiles(out_dir, what=f"the report in {out_dir}/") as stage:
        stage.replaces = [p.relative_to(out_dir) for p in (out_dir / "plots").glob("*.png")]
        staged = write_report(stage.root, summary, frames)
    return [out_dir / p.relative_to(stage.root) for p in staged]
