"""``detector.csv`` and ranking.md's "The failure detector against the truth": the stops
of the live detector classed by the simulator's truth (replay.verdict: *right*, *false*,
*unclear*; *missed losses*), per tracker and experiment and over all experiments.

Only runs judged from the truth (``verdict`` ``truth``) count.  ``false_stop_rate`` is the
false stops over the stops, with its 95 % Wilson interval (replay.report.stats); the
default detector's goal is at most 10 % for every tracker in the no-disturbance series
(issue 24).  Every stop counts (a replay with ``--reinit`` stops a run several times);
``by_reason``: per reason of a run's first stop, how many runs it stopped and how many of
those stops were right.
"""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from replay.report import stats as S
from replay.report.stats_report import ALL
from replay.report.tables import experiment_sort_key, tracker_sort_key

DETECTOR_COLUMNS = (
    "experiment",
    "tracker",
    "runs",
    "stops",
    "right",
    "false",
    "unclear",
    "missed_losses",
    "false_stop_rate",
    "false_stop_rate_ci_low",
    "false_stop_rate_ci_high",
    "by_reason",
)
GOAL = 0.10


def _truth_runs(summary: pd.DataFrame) -> pd.DataFrame:
    if "verdict" not in summary or "stops_false" not in summary:
        return summary.iloc[0:0]
    return summary[summary["verdict"].astype(str) == "truth"]


def _count(g: pd.DataFrame, col: str) -> int:
    return int(pd.to_numeric(g[col], errors="coerce").fillna(0).sum())


def _row(experiment: str, tracker: str, g: pd.DataFrame) -> dict[str, object]:
    """Every stop of the runs (replay with --reinit: several per run); ``by_reason``: the
    first stop of each run (the one its row names)."""
    stopped = g["stopped"].astype(bool)
    n, false = _count(g, "stops"), _count(g, "stops_false")
    ci = S.wilson_interval(false, n)
    reasons = []
    for reason, rg in g[stopped].groupby(g[stopped]["stop_reason"].astype(str), sort=True):
        right = int((rg["stop_class"].astype(str) == "right").sum())
        reasons.append(f"{reason} {len(rg)} ({right} right)")
    return {
        "experiment": experiment,
        "tracker": tracker,
        "runs": len(g),
        "stops": n,
        "right": _count(g, "stops_right"),
        "false": false,
        "unclear": _count(g, "stops_unclear"),
        "missed_losses": int(g["missed_loss"].astype(bool).sum()),
        "false_stop_rate": ci.estimate,
        "false_stop_rate_ci_low": ci.low,
        "false_stop_rate_ci_high": ci.high,
        "by_reason": "; ".join(reasons),
    }


def detector_table(summary: pd.DataFrame) -> pd.DataFrame:
    """One row per experiment x tracker, then per tracker over all experiments (``all``)."""
    runs = _truth_runs(summary)
    rows = []
    exps = sorted(runs["experiment"].astype(str).unique(), key=experiment_sort_key)
    trks = sorted(runs["tracker"].astype(str).unique(), key=tracker_sort_key)
    for exp in [*exps, ALL]:
        for trk in trks:
            g = runs[runs["tracker"].astype(str) == trk]
            if exp != ALL:
                g = g[g["experiment"].astype(str) == exp]
            if len(g):
                rows.append(_row(exp, trk, g))
    return pd.DataFrame(rows, columns=list(DETECTOR_COLUMNS))


def _pct(v: object) -> str:
    x = float(v) if isinstance(v, int | float) else float("nan")
    return "n/a" if x != x else f"{100 * x:.0f} %"


def detector_markdown(table: pd.DataFrame) -> str:
    """ranking.md's section: the stops classed by the truth (detector.csv)."""
    if table.empty:
        return ""
    lines = [
        "",
        "## The failure detector against the truth",
        "",
        "Each stop of the live detector classed by the simulator's truth (replay/verdict.py):",
        "*right* (the box that failed the check, or one in the second before, overlapped the",
        "true box by IoU < 0.1, or the target was out of view), *false* (IoU >= 0.5 with the",
        "true box: a good lock ended), else *unclear*; a *missed loss* is the target lost",
        "(out of view, no overlap for 1 s, vehicle displaced) with no stop within 1 s.",
        f"False-stop rate: false / stops [95 % Wilson]; goal at most {GOAL:.0%} in no-disturb.",
        "",
        "| experiment | tracker | runs | stops | right | false | unclear | missed | "
        "false-stop rate | stops by reason (right) |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in table.itertuples(index=False):
        rate = _pct(r.false_stop_rate)
        if r.stops:
            rate += f" [{_pct(r.false_stop_rate_ci_low)}, {_pct(r.false_stop_rate_ci_high)}]"
        lines.append(
            f"| {r.experiment} | {r.tracker} | {r.runs} | {r.stops} | {r.right} | {r.false} | "
            f"{r.unclear} | {r.missed_losses} | {rate} | {r.by_reason} |"
        )
    return "\n".join(lines) + "\n"


def write_detector(out_dir: Path, summary: pd.DataFrame) -> Path | None:
    """``detector.csv`` (None when no run was judged from the truth)."""
    table = detector_table(summary)
    if table.empty:
        return None
    path = out_dir / "detector.csv"
    table.to_csv(path, index=False)
    return path
