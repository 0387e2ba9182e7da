"""Per-cell intervals and paired comparisons of a summary: stats.csv, comparisons.csv.

A *cell* is an experiment x tracker (and ``all``: every experiment of the tracker); its
*runs* are the summary's rows (one per repeat in a bench, one per recording replayed).

- ``stats.csv``, one row per cell: ``runs``, ``fails``, ``fail_rate`` with its 95 %
  Wilson interval, and per metric ``<metric>``, ``<metric>_ci_low``, ``<metric>_ci_high``
  and ``<metric>_n``: the median of the per-run figures with its 95 % percentile
  bootstrap interval (``replay.report.stats``; the ``all`` cell resamples within each
  experiment). The paper's metrics (position and yaw error) are over the runs that did
  not fail, as the paper's table; the field's scores (success AUC, AO; shown, not
  compared) and the simulator's true displacement over every run (a failed run's drift
  is what happened to the vehicle).
- ``comparisons.csv``, one row per pair of trackers, scope (an experiment or ``all``) and
  metric: paired runs only (the same seed in a bench: the same world; the same recording
  in a replay); the exact Wilcoxon signed-rank test on the per-run figures (pairs where
  both did not fail, for the paper's metrics) or McNemar's exact test on the failures;
  Holm's correction within each scope and metric; ``significant`` at 5 %.
"""

from __future__ import annotations

import itertools
import math
from typing import Any, NamedTuple

import numpy as np
import pandas as pd

from replay.report import stats as S
from replay.report.tables import experiment_sort_key, tracker_sort_key

ALPHA = 0.05
ALL = "all"
#: (summary column, over which runs, label for people)
METRICS: tuple[tuple[str, str, str], ...] = (
    ("median_position_error_px", "good", "position error (px)"),
    ("median_yaw_error_rad", "good", "yaw error (rad)"),
    ("true_position_error_m", "all", "true displacement (m)"),
)
#: the field's scores (replay.metrics.field_scores), over every run: in stats.csv and
#: ranking.md's cells, not compared (higher is better; comparisons keep lower-is-better)
SCORES: tuple[tuple[str, str, str], ...] = (
    ("success_auc", "all", "success AUC"),
    ("ao", "all", "AO"),
)
FAIL = "fail"
COMPARISON_COLUMNS = (
    "scope",
    "metric",
    "tracker_a",
    "tracker_b",
    "pairs",
    "median_a",
    "median_b",
    "median_difference",
    "a_better",
    "b_better",
    "equal",
    "test",
    "statistic",
    "p_value",
    "p_holm",
    "significant",
    "better",
)


class Scope(NamedTuple):
    name: str  # an experiment or ALL
    rows: pd.DataFrame


def metrics_of(
    summary: pd.DataFrame, metrics: tuple[tuple[str, str, str], ...] = METRICS
) -> list[tuple[str, str, str]]:
    """The metrics the summary has figures for (true displacement: simulator runs only)."""
    out = []
    for col, which, label in metrics:
        if col in summary and pd.to_numeric(summary[col], errors="coerce").notna().any():
            out.append((col, which, label))
    return out


def _with_unit(summary: pd.DataFrame) -> pd.DataFrame:
    """``_unit``: what pairs runs of different trackers. A closed-loop bench run is its
    seed (same seed, same world; each tracker has its own recording); a replayed run is
    its recording (every tracker sees the same frames)."""
    df = summary.copy()
    seeded = df["seed"].notna() if "seed" in df else pd.Series(False, index=df.index)
    closed = df["pace"].astype(str) == "closedloop"
    unit = df["recording"].astype(str)
    use_seed = seeded & closed
    if use_seed.any():
        unit = unit.where(~use_seed, "seed " + df["seed"].astype("Int64").astype(str))
    df["_unit"] = unit
    df["_fail"] = df["fail"].astype(bool)
    return df


def scopes(summary: pd.DataFrame) -> list[Scope]:
    df = _with_unit(summary)
    exps = sorted(df["experiment"].astype(str).unique(), key=experiment_sort_key)
    out = [Scope(e, df[df["experiment"].astype(str) == e]) for e in exps]
    if exps:
        out.append(Scope(ALL, df))
    return out


def _trackers(df: pd.DataFrame) -> list[str]:
    return sorted(df["tracker"].astype(str).unique(), key=tracker_sort_key)


def _values(rows: pd.DataFrame, col: str, which: str) -> tuple[np.ndarray, list[str]]:
    sel = rows[~rows["_fail"]] if which == "good" else rows
    v = pd.to_numeric(sel[col], errors="coerce").to_numpy(float)
    return v, sel["experiment"].astype(str).tolist()


def cell_stats(summary: pd.DataFrame) -> pd.DataFrame:
    """stats.csv's rows (module doc), experiments in the paper's order, then ``all``."""
    metrics = metrics_of(summary) + metrics_of(summary, SCORES)
    records: list[dict[str, Any]] = []
    for scope in scopes(summary):
        for trk in _trackers(scope.rows):
            rows = scope.rows[scope.rows["tracker"].astype(str) == trk]
            fails = int(rows["_fail"].sum())
            rate = S.wilson_interval(fails, len(rows))
            rec: dict[str, Any] = {
                "experiment": scope.name,
                "tracker": trk,
                "runs": len(rows),
                "fails": fails,
                "fail_rate": rate.estimate,
                "fail_rate_ci_low": rate.low,
                "fail_rate_ci_high": rate.high,
            }
            for col, which, _ in metrics:
                v, exps = _values(rows, col, which)
                iv = S.bootstrap_median_ci(v, strata=exps if scope.name == ALL else None)
                rec.update(
                    {
                        col: iv.estimate,
                        f"{col}_ci_low": iv.low,
                        f"{col}_ci_high": iv.high,
                        f"{col}_n": int(np.isfinite(v).sum()),
                    }
                )
            records.append(rec)
    return pd.DataFrame(records)


def _paired(rows: pd.DataFrame, a: str, b: str, scope: str, cols: list[str]) -> pd.DataFrame:
    """One row per unit both trackers ran: their runs side by side (suffixes _a, _b)."""
    key = ["_unit"] if scope != ALL else ["experiment", "_unit"]
    keep = [*key, "_fail", *cols]
    ra = rows.loc[rows["tracker"].astype(str) == a, keep].drop_duplicates(key)
    rb = rows.loc[rows["tracker"].astype(str) == b, keep].drop_duplicates(key)
    return ra.merge(rb, on=key, suffixes=("_a", "_b"), sort=True)


def _compare(pairs: pd.DataFrame, col: str, which: str) -> dict[str, Any]:
    if col == FAIL:
        fa, fb = pairs["_fail_a"].to_numpy(bool), pairs["_fail_b"].to_numpy(bool)
        res = S.mcnemar_exact(fa, fb)
        return {
            "pairs": len(pairs),
            "median_a": float(fa.mean()) if len(fa) else math.nan,
            "median_b": float(fb.mean()) if len(fb) else math.nan,
            "median_difference": float((fa.astype(float) - fb).mean()) if len(fa) else math.nan,
            "a_better": int((~fa & fb).sum()),
            "b_better": int((fa & ~fb).sum()),
            "equal": int((fa == fb).sum()),
            "test": "mcnemar_exact",
            "statistic": res.statistic,
            "p_value": res.p_value,
        }
    if which == "good":
        pairs = pairs[~pairs["_fail_a"] & ~pairs["_fail_b"]]
    x = pd.to_numeric(pairs[f"{col}_a"], errors="coerce").to_numpy(float)
    y = pd.to_numeric(pairs[f"{col}_b"], errors="coerce").to_numpy(float)
    ok = np.isfinite(x) & np.isfinite(y)
    x, y = x[ok], y[ok]
    res = S.wilcoxon_signed_rank(x, y)
    med = lambda v: float(np.median(v)) if v.size else math.nan  # noqa: E731
    return {
        "pairs": int(x.size),
        "median_a": med(x),
        "median_b": med(y),
        "median_difference": med(x - y),
        "a_better": int((x < y).sum()),
        "b_better": int((x > y).sum()),
        "equal": int((x == y).sum()),
        "test": "wilcoxon_exact",
        "statistic": res.statistic,
        "p_value": res.p_value,
    }


def comparisons(summary: pd.DataFrame, alpha: float = ALPHA) -> pd.DataFrame:
    """comparisons.csv's rows (module doc); lower is better for every metric."""
    metrics = [(c, w) for c, w, _ in metrics_of(summary)] + [(FAIL, "all")]
    records: list[dict[str, Any]] = []
    cols = [c for c, _ in metrics if c != FAIL]
    for scope in scopes(summary):
        trks = _trackers(scope.rows)
        families: dict[str, list[dict[str, Any]]] = {col: [] for col, _ in metrics}
        for a, b in itertools.combinations(trks, 2):
            pairs = _paired(scope.rows, a, b, scope.name, cols)  # once for every metric
            for col, which in metrics:
                families[col].append(
                    {
                        "scope": scope.name,
                        "metric": col,
                        "tracker_a": a,
                        "tracker_b": b,
                        **_compare(pairs, col, which),
                    }
                )
        for family in families.values():
            adjusted = S.holm([r["p_value"] for r in family])
            for rec, p in zip(family, adjusted, strict=True):
                sig = bool(math.isfinite(p) and p < alpha)
                rec["p_holm"] = p
                rec["significant"] = sig
                rec["better"] = _better(rec) if sig else ""
                records.append(rec)
    return pd.DataFrame(records, columns=list(COMPARISON_COLUMNS))


def _better(rec: dict[str, Any]) -> str:
    """The better tracker of a significant comparison: fewer failures (McNemar), or the
    one whose figures are lower (Wilcoxon: W+ of a - b above its null mean n(n+1)/4)."""
    if rec["test"] == "mcnemar_exact":
        a_wins = rec["a_better"] > rec["b_better"]
    else:
        n = rec["a_better"] + rec["b_better"]
        a_wins = rec["statistic"] < n * (n + 1) / 4
    return str(rec["tracker_a"] if a_wins else rec["tracker_b"])
