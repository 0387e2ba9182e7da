"""Interval plots: per experiment (and over all), each tracker's median with its 95 %
bootstrap interval for every metric, and its failure rate with the 95 % Wilson
interval. ``plots/{experiment}-intervals.png``, beside the box plots (replay.report.plots)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from replay.report.plots import safe_name
from replay.report.stats_report import ALL


def plot_intervals(
    stats: pd.DataFrame, scope: str, metrics: list[tuple[str, str, str]], path: Path
) -> Path:
    """One PNG: a panel per metric and one for the failure rate, trackers along x."""
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    rows = stats[stats["experiment"] == scope]
    trks = rows["tracker"].astype(str).tolist()
    x = np.arange(len(trks))
    panels = [(col, label) for col, _, label in metrics] + [("fail_rate", "failure rate")]
    fig, axes = plt.subplots(
        1, len(panels), figsize=(max(3.2, 0.55 * len(trks) + 1.6) * len(panels), 3.8), squeeze=False
    )
    title = "all experiments" if scope == ALL else scope
    for ax, (col, label) in zip(axes[0], panels, strict=True):
        est = pd.to_numeric(rows[col], errors="coerce").to_numpy(float)
        lo = pd.to_numeric(rows[f"{col}_ci_low"], errors="coerce").to_numpy(float)
        hi = pd.to_numeric(rows[f"{col}_ci_high"], errors="coerce").to_numpy(float)
        ok = np.isfinite(est)
        yerr = np.vstack([np.where(ok, est - lo, 0.0), np.where(ok, hi - est, 0.0)])
        ax.errorbar(x[ok], est[ok], yerr=yerr[:, ok], fmt="o", capsize=4, color="tab:blue")
        for xi in x[~ok]:  # every run failed: no error figure
            ax.annotate(
                "FAIL",
                (xi, 0.0),
                ha="center",
                va="bottom",
                color="tab:red",
                xycoords=("data", "axes fraction"),
                fontsize=8,
            )
        ax.set_xticks(x, trks, rotation=30)
        ax.set_xlim(-0.6, len(trks) - 0.4)
        if col == "fail_rate":
            ax.set_ylim(-0.03, 1.03)
            n = rows["runs"].to_numpy(int)
            for xi, ni, k in zip(x, n, rows["fails"].to_numpy(int), strict=True):
                ax.annotate(
                    f"{k}/{ni}",
                    (xi, 1.0),
                    ha="center",
                    va="top",
                    fontsize=7,
                    xycoords=("data", "axes fraction"),
                )
        ax.set_title(f"{title}: {label}", fontsize=9)
        ax.set_ylabel(
            f"{label}, median, 95 % CI" if col != "fail_rate" else "failure rate, 95 % Wilson CI",
            fontsize=8,
        )
        ax.grid(axis="y", alpha=0.3)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def write_interval_plots(
    out_dir: Path, stats: pd.DataFrame, metrics: list[tuple[str, str, str]]
) -> list[Path]:
    if stats.empty:
        return []
    written = []
    for scope in dict.fromkeys(stats["experiment"].astype(str)):
        path = out_dir / "plots" / f"{safe_name(scope)}-intervals.png"
        written.append(plot_intervals(stats, scope, metrics, path))
    return written
