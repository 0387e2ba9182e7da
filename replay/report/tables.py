"""The summary table (one row per recording x tracker) and the paper's results table.

The paper's table has the experiments as rows (``no-disturb-s``, ``bubble-disturb-s``,
``with-disturb-s``, then the ladder's), the trackers as columns, and in each cell the
median position error (px) and the median yaw error (rad) of the run, or FAIL;
an average row closes it.  When a cell holds several runs (repeats, or several
recordings replayed with one tracker) it shows the median over the runs that did
not fail with its 95 % bootstrap interval (``replay.report.stats``, the figures of
stats.csv) and how many failed, e.g. ``17.2 [15.0, 19.1] / 0.115 [0.10, 0.12] (1/3 FAIL)``.
Averages are the means over all runs of a tracker that did not fail.
"""

from __future__ import annotations

import functools
import math
import re
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import pandas as pd

from replay.errors import ReplayError

#: summary columns, in order (timing columns last and listed in TIMING_COLUMNS)
SUMMARY_COLUMNS = (
    "recording",
    "acquisition",
    "experiment",
    "disturbance",
    "object",
    "repeat",
    "recorded_tracker",
    "tracker",
    "pace",
    "segments",
    "frames",
    "processed",
    "median_position_error_px",
    "mean_position_error_px",
    "p95_position_error_px",
    "median_yaw_error_rad",
    "fail",
    "first_failed_frame",
    "fail_reason",
    "criterion_fail",
    "criterion_fail_reason",
    "criterion_failed_frame",
    "failures",
    "failures_per_100",
    "reinit",
    "reference",
    "verdict",
    "system_fail",
    "system_fail_reason",
    "tracker_fail",
    "tracker_fail_reason",
    "tracker_failed_frame",
    "stopped",
    "stop_reason",
    "stop_frame",
    "stop_iou",
    "stop_class",
    "stops",
    "stops_right",
    "stops_false",
    "stops_unclear",
    "missed_loss",
    "success_auc",
    "precision_20px",
    "norm_precision",
    "ao",
    "sr50",
    "sr75",
    "score_frames",
    "fidelity",
    "fidelity_frames",
    "truncated",
    "damaged",
    "note",
)
#: columns that depend on the machine's speed: excluded from determinism checks
TIMING_COLUMNS = ("fps", "update_ms_median", "update_ms_mean", "wall_s")

DISTURBANCE_ORDER = ("no", "bubble", "with")
OBJECT_ORDER = ("s", "l")
TRACKER_ORDER = ("boosting", "mil", "medianflow", "mosse", "tld", "kcf", "csrt", "truth")


#: what a saved summary row must have for the report to mean anything: text columns
REQUIRED_TEXT = ("recording", "experiment", "tracker", "pace")
#: ... and numbers (or empty: null in JSON, an empty CSV cell)
REQUIRED_NUMBERS = ("median_position_error_px", "median_yaw_error_rad")
_TRUE, _FALSE = ("true", "1", "1.0", "yes"), ("false", "0", "0.0", "no")
#: the summary's error columns (median_position_error_px, true_yaw_error_rad, ...)
_ERROR_COLUMN = re.compile(r"_error_(px|rad|m)(_max)?$")


def _is_missing(value: object) -> bool:
    return value is None or value is pd.NA or (isinstance(value, float) and math.isnan(value))


def validate_rows(rows: object, source: str) -> list[dict]:
    """The run rows of a saved summary (``summary.json``, ``summary.csv``), checked before
    anything is built from them: a summary from another tool, or one edited by hand into
    something else, is a one-line ReplayError naming the row and the column.  ``fail``
    comes back as a bool."""

    if not isinstance(rows, list) or not rows:
        msg = f"{source}: not a rovlock summary (expected a non-empty list of runs)"
        raise ReplayError(msg)
    out = []
    for i, row in enumerate(rows, 1):
        if not isinstance(row, dict):
            msg = f"{source}: run {i} is not an object of columns: not a rovlock summary"
            raise ReplayError(msg)
        row = dict(row)
        missing = [c for c in (*REQUIRED_TEXT, *REQUIRED_NUMBERS, "fail") if c not in row]
        if missing:
            msg = f"{source}: not a rovlock summary, run {i} has no {', '.join(missing)}"
            raise ReplayError(msg)
        for col in REQUIRED_TEXT:
            if not isinstance(row[col], str) or not row[col].strip():
                said = "empty" if _is_missing(row[col]) else repr(row[col])
                msg = f"{source}: run {i}: {col} is {said}, expected a name"
                raise ReplayError(msg)
        for col in REQUIRED_NUMBERS:
            v = row[col]
            if not _is_missing(v) and (isinstance(v, bool) or not isinstance(v, int | float)):
                msg = f"{source}: run {i}: {col} is {v!r}, expected a number or empty"
                raise ReplayError(msg)
        for col, v in row.items():  # an error is a distance or an angle: finite, >= 0
            if (
                _ERROR_COLUMN.search(str(col))
                and isinstance(v, int | float)
                and not (isinstance(v, bool) or _is_missing(v) or (math.isfinite(v) and v >= 0))
            ):
                msg = (
                    f"{source}: run {i}: {col} is {v!r}, expected a finite number >= 0 "
                    "or empty (an error cannot be negative or infinite)"
                )
                raise ReplayError(msg)
        fail = str(row["fail"]).strip().lower()
        if fail not in (*_TRUE, *_FALSE):
            msg = f"{source}: run {i}: fail is {row['fail']!r}, expected True or False"
            raise ReplayError(msg)
        row["fail"] = fail in _TRUE
        out.append(row)
    seen: dict[str, int] = {}
    for i, row in enumerate(out, 1):  # every column the same, timings too: one run twice
        key = repr(sorted((str(k), repr(v)) for k, v in row.items()))
        if key in seen:
            msg = (
                f"{source}: run {i} is run {seen[key]} again ({row['recording']}, "
                f"{row['tracker']}, {row['pace']}): a run listed twice would count twice"
            )
            raise ReplayError(msg)
        seen[key] = i
    return out


def build_summary(rows: list[dict]) -> pd.DataFrame:
    """The summary DataFrame from run rows (dicts, e.g. ``RunResult.row``).

    Every column of ``SUMMARY_COLUMNS`` and ``TIMING_COLUMNS`` is there (missing ones
    as NA), extra keys kept between them; rows sorted by recording, then the paper's
    tracker order, then pace.  Stable API (used by replay.bench.cli / closedloop).
    """
    df = pd.DataFrame(rows)
    for col in (*SUMMARY_COLUMNS, *TIMING_COLUMNS):
        if col not in df.columns:
            df[col] = pd.NA
    extra = [c for c in df.columns if c not in SUMMARY_COLUMNS and c not in TIMING_COLUMNS]
    df = df[[*SUMMARY_COLUMNS, *extra, *TIMING_COLUMNS]]
    if len(df):
        order = {t: i for i, t in enumerate(TRACKER_ORDER)}
        key = df["tracker"].map(lambda t: order.get(t, len(order)))
        df = (
            df.assign(_k=key)
            .sort_values(["recording", "_k", "tracker", "pace"], kind="stable")
            .drop(columns="_k")
            .reset_index(drop=True)
        )
    return df


def deterministic_part(summary: pd.DataFrame) -> pd.DataFrame:
    """The summary without the timing columns (identical inputs give identical frames)."""
    return summary.drop(columns=[c for c in TIMING_COLUMNS if c in summary.columns])


def experiment_sort_key(name: str) -> tuple:
    parts = name.split("-disturb-", 1)
    if len(parts) == 2:
        dist, obj = parts
        d = DISTURBANCE_ORDER.index(dist) if dist in DISTURBANCE_ORDER else len(DISTURBANCE_ORDER)
        o = OBJECT_ORDER.index(obj) if obj in OBJECT_ORDER else len(OBJECT_ORDER)
        return (o, obj, d, name)
    return (len(OBJECT_ORDER) + 1, name, 0, name)


def tracker_sort_key(name: str) -> tuple:
    return (TRACKER_ORDER.index(name) if name in TRACKER_ORDER else len(TRACKER_ORDER), name)


@dataclass(frozen=True)
class Cell:
    position_px: float  # NaN when every run failed
    yaw_rad: float
    runs: int
    failed: int
    #: 95 % bootstrap intervals of the medians (replay.report.stats; as in stats.csv), NaN if none
    position_ci: tuple[float, float] = (math.nan, math.nan)
    yaw_ci: tuple[float, float] = (math.nan, math.nan)

    @property
    def all_failed(self) -> bool:
        return self.runs > 0 and self.failed == self.runs


@dataclass(frozen=True)
class PaperTable:
    experiments: list[str]
    trackers: list[str]
    cells: dict[tuple[str, str], Cell]
    average: dict[str, Cell]


def _cell(group: pd.DataFrame) -> Cell:
    from replay.report.stats import bootstrap_median_ci

    fails = group["fail"].astype(bool)
    good = group[~fails]
    pos = pd.to_numeric(good["median_position_error_px"], errors="coerce").dropna()
    yaw = pd.to_numeric(good["median_yaw_error_rad"], errors="coerce").dropna()
    pci = bootstrap_median_ci(pos.to_numpy(float))
    yci = bootstrap_median_ci(yaw.to_numpy(float))
    return Cell(
        position_px=float(pos.median()) if len(pos) else math.nan,
        yaw_rad=float(yaw.median()) if len(yaw) else math.nan,
        runs=len(group),
        failed=int(fails.sum()),
        position_ci=(pci.low, pci.high),
        yaw_ci=(yci.low, yci.high),
    )


def paper_table(summary: pd.DataFrame) -> PaperTable:
    """The paper's table from a summary (needs experiment, tracker, fail and the two
    median columns): experiments as rows, trackers as columns, cells over the runs."""
    if summary.empty:
        return PaperTable([], [], {}, {})
    experiments = sorted(summary["experiment"].astype(str).unique(), key=experiment_sort_key)
    trackers = sorted(summary["tracker"].astype(str).unique(), key=tracker_sort_key)
    cells: dict[tuple[str, str], Cell] = {}
    for (exp, trk), group in summary.groupby(["experiment", "tracker"], sort=False):
        cells[(str(exp), str(trk))] = _cell(group)
    average: dict[str, Cell] = {}
    for trk, group in summary.groupby("tracker", sort=False):
        fails = group["fail"].astype(bool)
        good = group[~fails]
        pos = pd.to_numeric(good["median_position_error_px"], errors="coerce").dropna()
        yaw = pd.to_numeric(good["median_yaw_error_rad"], errors="coerce").dropna()
        average[str(trk)] = Cell(
            position_px=float(pos.mean()) if len(pos) else math.nan,
            yaw_rad=float(yaw.mean()) if len(yaw) else math.nan,
            runs=len(group),
            failed=int(fails.sum()),
        )
    return PaperTable(experiments, trackers, cells, average)


def _cell_of(table: PaperTable, experiment: str, tracker: str) -> Cell | None:
    return table.cells.get((experiment, tracker))


def _num(v: float, digits: int) -> str:
    return f"{v:.{digits}f}" if math.isfinite(v) else "n/a"


def _with_ci(v: float, ci: tuple[float, float], digits: int, runs: int) -> str:
    """``median [low, high]`` for a cell of several runs, the bare median for one."""
    if runs < 2 or not all(math.isfinite(c) for c in ci):
        return _num(v, digits)
    return f"{_num(v, digits)} [{_num(ci[0], digits)}, {_num(ci[1], digits)}]"


def _cell_text(cell: Cell | None, *, tex: bool = False) -> tuple[str, str, str]:
    """(position, yaw, fail note) texts for one cell; a cell of several runs shows the
    intervals and fails/runs."""
    if cell is None or cell.runs == 0:
        return ("", "", "")
    if cell.all_failed:
        return ("FAIL", "FAIL", f"{cell.failed}/{cell.runs}" if cell.runs > 1 else "")
    note = f"{cell.failed}/{cell.runs} FAIL" if cell.failed or cell.runs > 1 else ""
    return (
        _with_ci(cell.position_px, cell.position_ci, 1, cell.runs),
        _with_ci(cell.yaw_rad, cell.yaw_ci, 3, cell.runs),
        note,
    )


def to_markdown(table: PaperTable) -> str:
    """The table as GitHub Markdown (``table.md``): "pos / yaw" per cell, **FAIL**."""
    lines = [
        "Median position error (px) / median yaw error (rad) per experiment and tracker;",
        "FAIL where the position lock failed (the verdict, below the table says which",
        "kind: replay/verdict.py). Average: mean over the runs that did not fail.",
        *(
            []
            if all(c.runs < 2 for c in table.cells.values())
            else [
                "Cells of several runs: the median of the per-run medians over the runs that did",
                "not fail [95 % bootstrap interval] (failed/runs; stats.csv, ranking.md).",
            ]
        ),
        "",
        "| experiment | " + " | ".join(table.trackers) + " |",
        "|---|" + "---|" * len(table.trackers),
    ]

    def row(label: str, get: Callable[[str], Cell | None]) -> str:
        texts = []
        for trk in table.trackers:
            pos, yaw, note = _cell_text(get(trk))
            if pos == "FAIL":
                texts.append("**FAIL**" + (f" ({note})" if note else ""))
            elif pos:
                texts.append(f"{pos} / {yaw}" + (f" ({note})" if note else ""))
            else:
                texts.append("")
        return f"| {label} | " + " | ".join(texts) + " |"

    for exp in table.experiments:
        lines.append(row(exp, functools.partial(_cell_of, table, exp)))
    lines.append(row("**average**", table.average.get))
    fails = [f"{table.average[t].failed}/{table.average[t].runs}" for t in table.trackers]
    lines.append("| failed runs | " + " | ".join(fails) + " |")
    return "\n".join(lines) + "\n"


def _tex_escape(text: str) -> str:
    return text.replace("\\", r"\textbackslash{}").replace("_", r"\_").replace("&", r"\&")


def to_latex(table: PaperTable) -> str:
    """The table as a LaTeX ``table`` environment (``table.tex``), px and rad columns."""
    n = len(table.trackers)
    head = " & ".join(rf"\multicolumn{{2}}{{c}}{{{_tex_escape(t)}}}" for t in table.trackers)
    units = " & ".join(["px & rad"] * n)
    out = [
        r"\begin{table}[t]",
        r"\centering",
        r"\caption{Median position error (px) and median yaw error (rad) per experiment and"
        r" tracker; FAIL where the tracker lost the target.}",
        r"\begin{tabular}{l" + "rr" * n + "}",
        r"\hline",
        rf"Experiment & {head} \\",
        rf" & {units} \\",
        r"\hline",
    ]

    def row(label: str, get: Callable[[str], Cell | None]) -> str:
        parts = []
        for trk in table.trackers:
            pos, yaw, note = _cell_text(get(trk))
            if pos == "FAIL":
                parts.append(r"\multicolumn{2}{c}{FAIL" + (f" ({note})" if note else "") + "}")
            else:
                mark = r"$^\dagger$" if "FAIL" in note and not note.startswith("0/") else ""
                runs = f" ({note.removesuffix(' FAIL')})" if note else ""
                parts.append(f"{pos}{mark} & {yaw}{runs}")
        return f"{label} & " + " & ".join(parts) + r" \\"

    for exp in table.experiments:
        out.append(row(_tex_escape(exp), functools.partial(_cell_of, table, exp)))
    out.append(r"\hline")
    out.append(row("Average", table.average.get))
    out += [r"\hline", r"\end{tabular}"]
    partial = [*table.cells.values(), *table.average.values()]
    if any(c.failed and not c.all_failed for c in partial):
        out.append(
            r"\\[2pt]{\footnotesize $^\dagger$ some runs of the cell failed; median"
            r" over the others.}"
        )
    out.append(r"\end{table}")
    return "\n".join(out) + "\n"


def write_tables(summary: pd.DataFrame, out_dir: Path) -> tuple[Path, Path]:
    """Write ``out_dir/table.md`` and ``out_dir/table.tex``; returns (md, tex)."""
    table = paper_table(summary)
    md = out_dir / "table.md"
    tex = out_dir / "table.tex"
    md.write_text(to_markdown(table) + verdict_lines(summary) + damaged_lines(summary), "utf-8")
    tex.write_text(to_latex(table), encoding="utf-8")
    return md, tex


def verdict_lines(summary: pd.DataFrame) -> str:
    """Below the table: which verdict its FAILs are, the tracker failures among them and
    the stops per reason (how many of them the truth says were right)."""
    if "verdict" not in summary or summary.empty:
        return ""
    kinds = summary["verdict"].fillna("stop+error").astype(str).value_counts()
    lines = ["", "Verdict: " + ", ".join(f"{k} ({n} runs)" for k, n in sorted(kinds.items()))]
    lines.append(
        "(truth: the simulator's; the system FAILs when stopped, or the target out of view or "
        "not overlapped by the held box for over 1 s, or the vehicle displaced beyond half "
        "its stand-off for 3 s; the tracker FAILs when it lost the target while held. stop+error: "
        "the stop or the error rule, no truth.)"
    )
    per = []
    for trk in sorted(summary["tracker"].astype(str).unique(), key=tracker_sort_key):
        g = summary[summary["tracker"].astype(str) == trk]
        tf = int(g["tracker_fail"].fillna(False).astype(bool).sum())
        sf = int(g["fail"].astype(bool).sum())
        per.append(f"{trk} {sf}/{len(g)} system, {tf}/{len(g)} tracker")
    lines.append("FAIL per tracker: " + "; ".join(per) + ".")
    stopped = summary[summary["stopped"].fillna(False).astype(bool)]
    if len(stopped):
        parts = []
        for reason, g in stopped.groupby(stopped["stop_reason"].astype(str), sort=True):
            right = int((g["stop_class"].astype(str) == "right").sum())
            parts.append(f"{reason} {len(g)} ({right} right by the truth)")
        lines.append("Stops by reason: " + "; ".join(parts) + " (detector.csv).")
    return "\n".join(lines) + "\n"


def damaged_lines(summary: pd.DataFrame) -> str:
    """Below the table: the runs over damaged recordings, which are not results like the
    others (their damaged frames were left out, the tracker jumped over them)."""
    if "damaged" not in summary:
        return ""
    runs = [
        (str(r["acquisition"]), str(r["tracker"]), str(r["damaged"]))
        for r in summary.to_dict(orient="records")
        if isinstance(r.get("damaged"), str) and r["damaged"]
    ]
    if not runs:
        return ""
    lines = [
        "",
        "DAMAGED recordings: their damaged parts were left out, the results are over "
        "the intact frames only:",
    ]
    lines += [f"- {acq} ({trk}): {what}" for acq, trk, what in runs]
    return "\n".join(lines) + "\n"
