"""Box plots per experiment, like the paper's figures.

One PNG per experiment, ``plots/{experiment}.png``: on the left the per-frame
position error (px) by tracker, on the right the per-frame absolute yaw error
(rad) by tracker, over every processed frame of every run of that experiment.
Trackers whose run failed are labelled ``name (FAIL)``.  Rendered with the Agg
backend (no display needed).
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from pathlib import Path

import numpy as np
import pandas as pd

from replay.report.tables import experiment_sort_key, tracker_sort_key


def safe_name(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9._-]+", "_", text) or "experiment"


def plot_experiment(
    frames: pd.DataFrame, failed: set[str] | Mapping[str, str], experiment: str, path: Path
) -> Path:
    """One PNG at ``path``: box plots of ``position_error_px`` and ``|yaw_error_rad|`` by
    ``tracker`` over the rows of ``frames``; trackers in ``failed`` get "(FAIL)" (a
    mapping gives the mark per tracker, e.g. ``{"kcf": "1/2 FAIL"}``)."""
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    trackers = sorted(frames["tracker"].astype(str).unique(), key=tracker_sort_key)
    pos, yaw, labels = [], [], []
    for trk in trackers:
        sel = frames[frames["tracker"] == trk]
        p = pd.to_numeric(sel["position_error_px"], errors="coerce").to_numpy(float)
        y = np.abs(pd.to_numeric(sel["yaw_error_rad"], errors="coerce").to_numpy(float))
        pos.append(p[np.isfinite(p)])
        yaw.append(y[np.isfinite(y)])
        mark = (
            failed.get(trk, "")
            if isinstance(failed, Mapping)
            else ("FAIL" if trk in failed else "")
        )
        labels.append(f"{trk} ({mark})" if mark else trk)
    fig, axes = plt.subplots(1, 2, figsize=(max(6.0, 1.3 * len(trackers) + 3.0) * 1.6, 4.2))
    for ax, data, title, unit in (
        (axes[0], pos, "position error", "px"),
        (axes[1], yaw, "yaw error", "rad"),
    ):
        shown = [d if d.size else np.array([np.nan]) for d in data]
        ax.boxplot(shown, tick_labels=labels, showfliers=True, flierprops={"markersize": 2})
        ax.set_title(f"{experiment}: {title}")
        ax.set_ylabel(f"|{title}| ({unit})" if unit == "rad" else f"{title} ({unit})")
        ax.tick_params(axis="x", labelrotation=30)
        ax.grid(axis="y", alpha=0.3)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def write_plots(frames: pd.DataFrame, summary: pd.DataFrame, out_dir: Path) -> list[Path]:
    """One box-plot PNG per experiment in ``out_dir/plots``; returns the paths.

    ``frames`` needs experiment, tracker, position_error_px, yaw_error_rad (and
    ``processed`` when present: only those rows); ``summary`` gives the FAIL marks.
    """
    if frames.empty:
        return []
    processed = frames[frames["processed"].astype(bool)] if "processed" in frames else frames
    written = []
    experiments = sorted(processed["experiment"].astype(str).unique(), key=experiment_sort_key)
    for exp in experiments:
        sel = processed[processed["experiment"] == exp]
        srows = summary[summary["experiment"] == exp]
        failed: dict[str, str] = {}
        for trk, group in srows.groupby("tracker"):
            n, k = len(group), int(group["fail"].astype(bool).sum())
            if k:
                failed[str(trk)] = "FAIL" if k == n else f"{k}/{n} FAIL"
        path = out_dir / "plots" / f"{safe_name(exp)}.png"
        written.append(plot_experiment(sel, failed, exp, path))
    return written
