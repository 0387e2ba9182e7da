"""The README's bench tables from a ``rovlock bench --policies stop,trust`` folder.

    python docs/scripts/readme_bench_tables.py DIR [--check]

Prints, in Markdown: per tracker over the whole plan, the system and tracker FAILs under
each policy with their Wilson intervals, the runs where the tracker lost the object (the
verdict without the displacement rule), the FAILs by their first reason, the stops and the
false ones, the median AUC and AO, and the paper's FAILs beside them; then per experiment
the system FAILs under both policies; then the detector's false-stop rate per tracker on
the no-disturbance series (the goal of issue 24: at most 10 %).

``lost_object`` is a column of the bench's summary since c1c712d.  For a folder made
before it (the README's 5-repeat bench, at bf41a2c), it is computed here from each run's
``frames/*.parquet`` with the bench's own ``replay.verdict.judge_frames``, which
``replay.bench.rows.run_summary`` computes it with; ``--check``
recomputes it for a folder that has it and says whether every run agrees.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
import pandas as pd

from replay.report.stats import wilson_interval
from replay.verdict import judge_frames

TRACKERS = ("boosting", "mil", "medianflow", "mosse", "tld", "kcf", "csrt", "truth")
#: the paper's failed runs of 6 (PAPER-NOTES: 42 pool runs, 5 failures)
PAPER = {"boosting": 0, "mil": 1, "medianflow": 1, "mosse": 0, "tld": 0, "kcf": 3, "csrt": 0}
POLICIES = ("stop", "trust")


def _flag(series: pd.Series) -> pd.Series:
    return series.map(lambda v: str(v).strip().lower() in ("true", "1"))


def lost_object_of(folder: Path, row: pd.Series) -> bool:
    """The run's ``lost_object`` from its frames (module doc), by the bench's own
    ``judge_frames``; the lock box is the true box at the lock frame, where the bench
    locks (it differs from the ROI only by a MOSSE probe's few pixels, and only until the
    first update)."""
    stem = str(row["recording"]).removesuffix(".mcap")
    df = pd.read_parquet(folder / "frames" / f"{stem}.{row['tracker']}.closedloop.parquet")
    lock_box = tuple(df.iloc[0][["truth_x", "truth_y", "truth_w", "truth_h"]])
    stopped = _flag(pd.Series([row["stopped"]])).iloc[0]
    stop = (int(row["stop_frame"]), str(row["stop_reason"])) if stopped else None
    coasting = df["coasting"].to_numpy(bool)[1:] if "coasting" in df else np.zeros(0, bool)
    seqs = df["frame_seq"].to_numpy(np.int64)[1:]
    paused = int(seqs[int(np.argmax(coasting))]) - 1 if coasting.any() else None
    obj = str(row["object"])
    return bool(judge_frames(df, lock_box, stop, paused, obj).lost_object.tracker_fail)


def load(out: Path, *, check: bool = False) -> dict[str, pd.DataFrame]:
    got = {}
    for policy in POLICIES:
        folder = out / f"policy-{policy}"
        if not (folder / "summary.csv").is_file():
            continue
        summary = pd.read_csv(folder / "summary.csv")
        computed = [lost_object_of(folder, r) for _, r in summary.iterrows()]
        if "lost_object" in summary:
            have = _flag(summary["lost_object"]).tolist()
            if check and have != computed:
                bad = [
                    r
                    for r, a, b in zip(summary["recording"], have, computed, strict=True)
                    if a != b
                ]
                sys.exit(f"lost_object differs for {len(bad)} runs of {policy}: {bad[:3]}")
        else:
            summary["lost_object"] = computed
        for col in ("fail", "tracker_fail", "stopped", "lost_object"):
            summary[col] = _flag(summary[col])
        got[policy] = summary
    return got


def _rate(k: int, n: int) -> str:
    iv = wilson_interval(k, n)
    return f"{k}/{n} [{iv.low:.2f}, {iv.high:.2f}]"


def _reasons(g: pd.DataFrame) -> str:
    counts = g.loc[g["fail"], "fail_reason"].astype(str).value_counts()
    return ", ".join(f"{r} {n}" for r, n in counts.items()) or "-"


def per_tracker(runs: dict[str, pd.DataFrame]) -> str:
    lines = [
        "| tracker | system FAIL, stop | system FAIL, trust | tracker FAIL, stop / trust "
        "| lost the object, stop / trust | why (trust, first reason) | stops (false), "
        "stop / trust | AUC / AO, trust | displacement (m), trust | the paper's FAILs |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for trk in TRACKERS:
        s, t = (runs[p][runs[p]["tracker"] == trk] for p in POLICIES)
        if s.empty:
            continue
        n = len(s)
        lines.append(
            f"| {trk} | {_rate(int(s['fail'].sum()), n)} | {_rate(int(t['fail'].sum()), n)} "
            f"| {int(s['tracker_fail'].sum())} / {int(t['tracker_fail'].sum())} "
            f"| {int(s['lost_object'].sum())} / {int(t['lost_object'].sum())} "
            f"| {_reasons(t)} "
            f"| {int(s['stopped'].sum())} ({int((s['stop_class'] == 'false').sum())}) / "
            f"{int(t['stopped'].sum())} ({int((t['stop_class'] == 'false').sum())}) "
            f"| {t['success_auc'].median():.3f} / {t['ao'].median():.3f} "
            f"| {t['true_position_error_m'].median():.2f} "
            f"| {f'{PAPER[trk]}/6' if trk in PAPER else '-'} |"
        )
    return "\n".join(lines)


def per_experiment(runs: dict[str, pd.DataFrame]) -> str:
    s, t = runs["stop"], runs["trust"]
    exps = list(dict.fromkeys(s["experiment"]))
    trks = [x for x in TRACKERS if x in set(s["tracker"])]
    lines = [
        "| experiment | " + " | ".join(trks) + " |",
        "|---|" + "---|" * len(trks),
    ]
    order = {"no": 0, "bubble": 1, "with": 2}  # the paper's order: s first, then l
    for exp in sorted(exps, key=lambda e: (e.split("-")[-1] != "s", order.get(e.split("-")[0], 3))):
        cells = []
        for trk in trks:
            a = s[(s["experiment"] == exp) & (s["tracker"] == trk)]
            b = t[(t["experiment"] == exp) & (t["tracker"] == trk)]
            cells.append(
                f"{int(a['fail'].sum())} / {int(b['fail'].sum())} "
                f"(lost {int(b['lost_object'].sum())})"
            )
        lines.append(f"| {exp} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def detector(out: Path) -> str:
    det = pd.read_csv(out / "policy-stop" / "detector.csv")
    nod = det[det["experiment"].astype(str).str.startswith("no-disturb")]
    lines = [
        "| tracker | stops | right | false | unclear | false-stop rate [95 % Wilson] "
        "| missed losses |",
        "|---|---|---|---|---|---|---|",
    ]
    for trk in TRACKERS:
        g = nod[nod["tracker"] == trk]
        if g.empty:
            continue
        stops, false = int(g["stops"].sum()), int(g["false"].sum())
        rate = _rate(false, stops) if stops else "-"
        lines.append(
            f"| {trk} | {stops} | {int(g['right'].sum())} | {false} | "
            f"{int(g['unclear'].sum())} | {rate} | {int(g['missed_losses'].sum())} |"
        )
    return "\n".join(lines)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("out", type=Path)
    ap.add_argument("--check", action="store_true")
    args = ap.parse_args()
    runs = load(args.out, check=args.check)
    if args.check:
        n = sum(len(r) for r in runs.values())
        print(f"lost_object: the builder's and the frames' agree on all {n} runs")
        return 0
    print(per_tracker(runs), per_experiment(runs), detector(args.out), sep="\n\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
