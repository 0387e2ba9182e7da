"""``rovlock bench --severities S,...``: the whole bench at each disturbance severity.

Each severity runs every cell of the plan (tracker x object x disturbance x seed) with
``SimConfig.severity`` set (lockctl/sim: fewer bubbles, a narrower and slower pole
sweep, smaller pushes below 1.0), into its own folder ``DIR/severity-S/`` (recordings
and the usual report, so the recordings keep the paper's names).  Then, in ``DIR``:

- ``robustness.csv``: one row per (severity, experiment, tracker): ``runs``, ``fails``,
  ``fail_rate`` with its Wilson 95 % interval, and the median position error (px), yaw
  error (rad) and true position and yaw errors over the runs, each with its bootstrap
  95 % interval of the median when there are repeats (``replay.report.stats``; one run: the
  interval is the value itself);
- ``robustness.png``: per experiment, the fail rate of each tracker against severity,
  where each tracker starts to fail.

The ``no`` series has no severity; it is run at each severity like the rest (the
natural water and sensors do not change with it), which shows the seed-to-seed spread.
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pandas as pd

from replay.errors import ReplayError
from replay.options import sweep

COLUMNS = (
    "severity",
    "experiment",
    "tracker",
    "runs",
    "fails",
    "fail_rate",
    "fail_rate_low",
    "fail_rate_high",
    "median_position_error_px",
    "median_position_error_px_low",
    "median_position_error_px_high",
    "median_yaw_error_rad",
    "median_yaw_error_rad_low",
    "median_yaw_error_rad_high",
    "true_position_error_m",
    "true_position_error_m_low",
    "true_position_error_m_high",
    "true_yaw_error_rad",
    "true_yaw_error_rad_low",
    "true_yaw_error_rad_high",
)
_MEDIANS = (
    "median_position_error_px",
    "median_yaw_error_rad",
    "true_position_error_m",
    "true_yaw_error_rad",
)


def parse_severities(text: str) -> list[float]:
    """``0.25,0.5,1`` -> [0.25, 0.5, 1.0]; each in (0, 1], distinct."""
    try:
        values = [float(t) for t in text.split(",") if t.strip()]
    except ValueError:
        values = []
    if not values or len(set(values)) != len(values) or not all(0.0 < v <= 1.0 for v in values):
        msg = f"--severities {text!r} must be distinct numbers in (0, 1], e.g. 0.25,0.5,1"
        raise ReplayError(msg)
    return values


def folder(out: Path, severity: float) -> Path:
    return out / f"severity-{severity:g}"


def run_severities(args: argparse.Namespace, run_one: Callable[[argparse.Namespace], int]) -> int:
    """Run the bench once per severity (``run_one`` is ``rovlock bench``'s own run), then
    write robustness.csv and robustness.png; the worst exit status of the runs."""
    severities = parse_severities(args.severities)
    out = Path(args.out)
    status = sweep(
        args, run_one, option="severities", attr="severity", values=severities, folder=folder
    )
    table = robustness_table(out, severities)
    out.mkdir(parents=True, exist_ok=True)
    table.to_csv(out / "robustness.csv", index=False, float_format="%.6g")
    plot_robustness(table, out / "robustness.png")
    print(
        f"robustness: {out / 'robustness.csv'}, {out / 'robustness.png'} "
        f"({len(severities)} severities)"
    )
    return status


def robustness_table(out: Path, severities: list[float]) -> pd.DataFrame:
    """The rows of robustness.csv from each severity's summary.csv."""
    from replay.report.stats import bootstrap_median_ci, wilson_interval

    rows: list[dict[str, Any]] = []
    for severity in severities:
        path = folder(out, severity) / "summary.csv"
        if not path.is_file():
            continue  # every run of that severity failed to run: its errors were printed
        summary = pd.read_csv(path)
        for (exp, trk), sel in summary.groupby(["experiment", "tracker"], sort=False):
            fails = int(sel["fail"].astype(bool).sum())
            rate = wilson_interval(fails, len(sel))
            row: dict[str, Any] = {
                "severity": severity,
                "experiment": exp,
                "tracker": trk,
                "runs": len(sel),
                "fails": fails,
                "fail_rate": rate.estimate,
                "fail_rate_low": rate.low,
                "fail_rate_high": rate.high,
            }
            for col in _MEDIANS:
                values = pd.to_numeric(sel[col], errors="coerce").to_numpy(float)
                ci = bootstrap_median_ci(values)
                row[col], row[f"{col}_low"], row[f"{col}_high"] = ci
            rows.append(row)
    table = pd.DataFrame(rows, columns=list(COLUMNS))
    if not table.empty:
        from replay.report.tables import experiment_sort_key, tracker_sort_key

        table["_e"] = table["experiment"].map(experiment_sort_key)
        table["_t"] = table["tracker"].map(tracker_sort_key)
        table = table.sort_values(["_e", "_t", "severity"], kind="stable")
        table = table.drop(columns=["_e", "_t"]).reset_index(drop=True)
    return table


def plot_robustness(table: pd.DataFrame, path: Path) -> Path:
    """One panel per experiment: each tracker's fail rate (with its interval) by severity."""
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    exps = list(dict.fromkeys(table["experiment"].tolist())) or ["(no runs)"]
    cols = min(3, len(exps))
    rows = math.ceil(len(exps) / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(4.2 * cols, 3.2 * rows), squeeze=False)
    for ax, exp in zip(axes.ravel(), exps, strict=False):
        sel = table[table["experiment"] == exp]
        for trk, t in sel.groupby("tracker", sort=False):
            t = t.sort_values("severity")
            line = ax.plot(t["severity"], t["fail_rate"], marker="o", label=str(trk))[0]
            ax.fill_between(
                t["severity"],
                t["fail_rate_low"],
                t["fail_rate_high"],
                color=line.get_color(),
                alpha=0.12,
                linewidth=0,
            )
        ax.set_title(exp)
        ax.set_xlabel("severity")
        ax.set_ylabel("fail rate")
        ax.set_xlim(0.0, 1.05)
        ax.set_ylim(-0.05, 1.05)
        ax.grid(alpha=0.3)
        if not sel.empty:
            ax.legend(fontsize=7)
    for ax in axes.ravel()[len(exps) :]:
        ax.set_visible(False)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path
