"""``ranking.md``: the trackers ranked per experiment and overall, from stats.csv and
comparisons.csv (replay.report.stats_report), with which differences are significant at 5 %.

The rule (lower is better; paired tests, Holm-corrected within each experiment and
metric): tracker A **beats** B when A fails significantly less often (McNemar), or when
their failures do not differ significantly and A's position error is significantly
lower (Wilcoxon, over the pairs where neither failed). A tracker's rank is 1 + the
number of trackers that beat it, so trackers nobody tells apart share a rank; within a
rank they are listed by failure rate, then median position error. Every difference
not marked is a tie: not significant at 5 % with these runs.
"""

from __future__ import annotations

import math
from pathlib import Path

import pandas as pd

from replay.report import stats as S
from replay.report.stats_report import ALL, ALPHA, FAIL, SCORES, metrics_of

POSITION = "median_position_error_px"
DIGITS = {"median_position_error_px": 1, "median_yaw_error_rad": 3, "true_position_error_m": 3}

HEADER = """# Ranking of the trackers

Per experiment and over all experiments. Runs are paired: {unit}. Failures are compared
with McNemar's exact test, the per-run median position error with the exact Wilcoxon
signed-rank test over the pairs where neither run failed; p-values are Holm-corrected
within each experiment and metric, significant below {alpha:g}. A tracker **beats**
another when it fails significantly less often, or, failures not differing
significantly, its position error is significantly lower; its rank is 1 + the number of
trackers that beat it. Differences not listed under "beats" are **ties** (not
significant with these runs). Cells: median [95 % bootstrap CI]; fail rate [95 % Wilson
CI]. See stats.csv and comparisons.csv for every figure.

**Repeats needed.** With n pairs the smallest two-sided p an exact paired test can give
is 2/2^n, so no difference can be significant at 5 % with fewer than {alone} pairs even
alone; with {trackers} trackers ({comparisons} comparison(s) per experiment and metric)
Holm's correction needs **{need} pairs**: at least {need} repeats for a difference within
one experiment, and for the overall ranking at least {need_all} repeats of each of the
{experiments} experiments ({need} pairs over all). Fewer pairs are left where runs failed.
Here: {repeats}{verdict}.
"""


def _fmt(v: float, digits: int) -> str:
    return f"{v:.{digits}f}" if isinstance(v, int | float) and math.isfinite(v) else "n/a"


def interval_text(est: float, low: float, high: float, digits: int) -> str:
    if not math.isfinite(est):
        return "n/a"
    if low == high == est:
        return _fmt(est, digits)
    return f"{_fmt(est, digits)} [{_fmt(low, digits)}, {_fmt(high, digits)}]"


def beats(comp: pd.DataFrame, scope: str) -> dict[str, set[str]]:
    """{tracker: the trackers it beats} in ``scope`` by the module's rule."""
    out: dict[str, set[str]] = {}
    sel = comp[comp["scope"] == scope]
    fails = {(r.tracker_a, r.tracker_b): r for r in sel[sel["metric"] == FAIL].itertuples()}
    pos = {(r.tracker_a, r.tracker_b): r for r in sel[sel["metric"] == POSITION].itertuples()}
    for pair, f in fails.items():
        p = pos.get(pair)
        winner = (
            f.better if f.significant else (p.better if p is not None and p.significant else "")
        )
        if winner:
            loser = pair[1] if winner == pair[0] else pair[0]
            out.setdefault(str(winner), set()).add(str(loser))
    return out


def _scope_table(
    stats: pd.DataFrame, comp: pd.DataFrame, scope: str, metrics: list[tuple[str, str, str]]
) -> list[str]:
    rows = stats[stats["experiment"] == scope]
    trks = rows["tracker"].astype(str).tolist()
    won = beats(comp, scope)
    rank = {t: 1 + sum(t in won.get(o, set()) for o in trks) for t in trks}
    order = sorted(
        range(len(rows)),
        key=lambda i: (
            rank[trks[i]],
            rows["fail_rate"].iloc[i],
            _nan_last(rows[POSITION].iloc[i]) if POSITION in rows else 0.0,
            i,
        ),
    )
    head = ["rank", "tracker", "fails/runs", "fail rate"]
    head += [label for _, _, label in metrics] + ["beats", "tied with"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for i in order:
        r = rows.iloc[i]
        t = trks[i]
        beaten_by = {o for o in trks if t in won.get(o, set())}
        ties = [o for o in trks if o != t and o not in won.get(t, set()) and o not in beaten_by]
        cells = [
            str(rank[t]),
            t,
            f"{int(r['fails'])}/{int(r['runs'])}",
            interval_text(r["fail_rate"], r["fail_rate_ci_low"], r["fail_rate_ci_high"], 2),
        ]
        for col, _, _ in metrics:
            cells.append(
                interval_text(r[col], r[f"{col}_ci_low"], r[f"{col}_ci_high"], DIGITS.get(col, 3))
            )
        cells.append(", ".join(sorted(won.get(t, set()), key=trks.index)) or "-")
        cells.append(", ".join(ties) or "-")
        lines.append("| " + " | ".join(cells) + " |")
    return lines


def _nan_last(v: object) -> float:
    try:
        f = float(v)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        return math.inf
    return f if math.isfinite(f) else math.inf


def ranking_markdown(summary: pd.DataFrame, stats: pd.DataFrame, comp: pd.DataFrame) -> str:
    if stats.empty:
        return "# Ranking of the trackers\n\n(no runs)\n"
    metrics = metrics_of(summary) + metrics_of(summary, SCORES)  # the scores: shown only
    scopes_ = list(dict.fromkeys(stats["experiment"].astype(str)))
    exps = [s for s in scopes_ if s != ALL]
    n_trk = int(stats["tracker"].nunique())
    m = max(1, n_trk * (n_trk - 1) // 2)
    need = S.min_pairs_for(ALPHA, m)
    closed = "pace" in summary and (summary["pace"].astype(str) == "closedloop").all()
    unit = (
        "runs with the same seed see the same world (one recording per tracker and seed)"
        if closed
        else "every tracker is replayed on the same recordings (the unit is the recording)"
    )
    per_cell = stats[stats["experiment"] != ALL]["runs"]
    few = per_cell.max() < need
    verdict = (": too few for a difference within one experiment" if few else "") + (
        ", and for the overall ranking" if per_cell.max() * len(exps) < need else ""
    )
    lo, hi = int(per_cell.min()), int(per_cell.max())
    text = HEADER.format(
        verdict=verdict,
        unit=unit,
        alpha=ALPHA,
        alone=S.min_pairs_for(ALPHA),
        trackers=n_trk,
        comparisons=m,
        need=need,
        need_all=math.ceil(need / max(1, len(exps))),
        experiments=len(exps),
        repeats=f"{lo} repeats" if lo == hi else f"{lo}-{hi} repeats",
    )
    out = [text]
    for scope in scopes_:
        title = "All experiments" if scope == ALL else scope
        out += ["", f"## {title}", "", *_scope_table(stats, comp, scope, metrics)]
    return "\n".join(out) + "\n"


def write_ranking(
    out_dir: Path, summary: pd.DataFrame, stats: pd.DataFrame, comp: pd.DataFrame
) -> Path:
    from replay.report.detector import detector_markdown, detector_table

    path = out_dir / "ranking.md"
    text = ranking_markdown(summary, stats, comp) + detector_markdown(detector_table(summary))
    path.write_text(text, encoding="utf-8")
    return path
