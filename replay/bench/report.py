"""The bench's report and its cost model: the paper's table (replay's reporting) plus what
only the simulator knows, and the per-tracker compute costs charged in virtual time.

Files a bench writes in its folder, beside the recordings:

- ``table.md`` / ``table.tex``: the paper's table (``replay.report.tables``), then, in table.md,
  the simulator's own table: true displacement from the lock position (median, m), true
  yaw error (median, rad) and the frames per second the tracker processed in virtual time.
  Only seeded quantities: the same seeds and costs give the same bytes;
- ``summary.csv`` / ``summary.json`` / ``replay.json`` / ``frames/`` / ``plots/``: as a
  replay writes them (``replay.report.results``), one row per run, pace ``closedloop``;
- ``costs.json``: the cost model used (ms charged per update, and where they came from);
- ``wall.json``: wall-clock figures (run times, real update ms and fps): not deterministic.
"""

from __future__ import annotations

import math
import platform
import statistics
import time
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from recorder.files import read_json
from replay.bench.closed_loop import OVERHEAD_MS, REFERENCE_COSTS_MS
from replay.errors import ReplayError
from replay.report.stats import bootstrap_median_ci
from replay.report.tables import experiment_sort_key, tracker_sort_key

SIM_HEADER = """
## What only the simulator knows

Simulator figures (rovlock's own pool scene, not the paper's pool): per cell the
median true displacement of the vehicle from where it was at the lock (m), the median
true yaw error (rad), both over every frame after the lock (after a loss too: the
vehicle drifts; over several runs the median of the runs' medians, displacement with its
95 % bootstrap interval, failed runs included), and the frames per second the tracker
processed in virtual time (each update charged its compute cost, see costs.json).
`truth` is the simulator's oracle tracker: the controller alone.
"""


def _f(value: Any, digits: int) -> str:
    try:
        v = float(value)
    except (TypeError, ValueError):
        return "n/a"
    return f"{v:.{digits}f}" if math.isfinite(v) else "n/a"


def sim_table(summary: pd.DataFrame) -> str:
    """The simulator-only table as Markdown (deterministic for a deterministic summary)."""
    if summary.empty:
        return SIM_HEADER + "\n(no runs)\n"
    exps = sorted(summary["experiment"].astype(str).unique(), key=experiment_sort_key)
    trks = sorted(summary["tracker"].astype(str).unique(), key=tracker_sort_key)
    lines = [SIM_HEADER, "| experiment | " + " | ".join(trks) + " |", "|---|" + "---|" * len(trks)]

    def cell(sel: pd.DataFrame, *, pooled: bool = False) -> str:
        if sel.empty:
            return ""
        pos_v = pd.to_numeric(sel["true_position_error_m"], errors="coerce").to_numpy(float)
        pos = float(np.nanmedian(pos_v)) if np.isfinite(pos_v).any() else math.nan
        # as stats.csv: over every run; the pooled row resamples within each experiment
        strata = sel["experiment"].astype(str).tolist() if pooled else None
        ci = bootstrap_median_ci(pos_v, strata=strata)
        pos_text = _f(pos, 3) + (
            f" [{_f(ci.low, 3)}, {_f(ci.high, 3)}]"
            if len(sel) > 1 and math.isfinite(ci.low)
            else ""
        )
        yaw = pd.to_numeric(sel["true_yaw_error_rad"], errors="coerce").median()
        fps = pd.to_numeric(sel["processed_fps"], errors="coerce").median()
        fails = int(sel["fail"].astype(bool).sum())
        note = f" ({fails}/{len(sel)} FAIL)" if fails or len(sel) > 1 else ""
        return f"{pos_text} m / {_f(yaw, 3)} rad / {_f(fps, 1)} fps{note}"

    for exp in exps:
        sel = summary[summary["experiment"] == exp]
        lines.append(
            f"| {exp} | " + " | ".join(cell(sel[sel["tracker"] == t]) for t in trks) + " |"
        )
    lines.append(
        "| **all** | "
        + " | ".join(cell(summary[summary["tracker"] == t], pooled=True) for t in trks)
        + " |"
    )
    return "\n".join(lines) + "\n"


def write_bench_report(
    out: Path, rows: list[dict[str, Any]], frames: list[pd.DataFrame], meta: dict[str, Any]
) -> list[Path]:
    from replay.report.results import write_report, write_summary
    from replay.report.tables import build_summary

    summary = build_summary(rows)
    written = write_summary(summary, out, meta)
    all_frames = pd.concat(frames, ignore_index=True) if frames else pd.DataFrame()
    report = write_report(out, summary, all_frames)
    md = out / "table.md"
    with md.open("a", encoding="utf-8") as fh:
        fh.write(sim_table(summary))
    return [*written, *report]


# -- the cost model --------------------------------------------------------------------------
def reference_costs() -> dict[str, Any]:
    return {
        "source": "reference: median update ms at 640x480, ~120 px target, measured on "
        "the project's 2-core machines (docs/bench.md)",
        "costs_ms": dict(REFERENCE_COSTS_MS),
        "overhead_ms": OVERHEAD_MS,
    }


def load_costs(path: Path) -> dict[str, Any]:
    doc = read_json(path, "costs file", ReplayError)
    costs = doc.get("costs_ms") if isinstance(doc, dict) else None
    if not isinstance(costs, dict) or not all(
        isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v) and v >= 0
        for v in costs.values()
    ):
        msg = f'costs file {path} needs "costs_ms": {{tracker: milliseconds >= 0}}'
        raise ReplayError(msg)
    overhead = doc.get("overhead_ms", OVERHEAD_MS)
    if isinstance(overhead, bool) or not isinstance(overhead, int | float) or overhead < 0:
        msg = f"costs file {path}: overhead_ms must be a number >= 0"
        raise ReplayError(msg)
    return {
        "source": f"file {path}",
        "costs_ms": {k: float(v) for k, v in costs.items()},
        "overhead_ms": float(overhead),
    }


def _measure(name: str, frames: list[Any], box: Any) -> float:
    """Median update ms of ``name`` in its host (a plugin in its worker process, under the
    deadline): a tracker that fails is measured on its updates before the failure (a
    timeout on the very first counts as the deadline); its runs then fail with the
    reason, not the whole bench."""
    from lockctl.errors import LockctlError
    from lockctl.trackers.isolation import DEADLINE_S, host_tracker
    from lockctl.trackers.protocol import TIMEOUT, UnrecordableError

    try:
        tr = host_tracker(name)
        tr.init(frames[0], box)
    except UnrecordableError:
        raise  # bad input (NaN params, bad seeds): the bench refuses before it writes
    except LockctlError:
        return 0.0  # it cannot start: each of its runs says why
    times: list[float] = []
    try:
        for f in frames[1:]:
            t0 = time.perf_counter_ns()
            tr.update(f)
            took = (time.perf_counter_ns() - t0) / 1e6
            if tr.failure:
                times = times or ([DEADLINE_S * 1e3] if tr.failure == TIMEOUT else [])
                break
            times.append(took)
    finally:
        close = getattr(tr, "close", None)
        if callable(close):
            close()
    return round(statistics.median(times[3:] or times), 3) if times else 0.0


def measure_costs(trackers: list[str], n_frames: int = 40) -> dict[str, Any]:
    """Median update ms of each tracker on simulator frames (structure, no disturbance,
    the vehicle holding still), single-threaded OpenCV as in the runs, on this machine."""
    import cv2

    from lockctl.sim.config import SimConfig
    from lockctl.sim.lockstep import Lockstep
    from lockctl.video.frames import decode_jpeg, encode_jpeg

    sim = Lockstep(SimConfig(object="s", disturbance="no", seed=0))
    period = sim.config.frame_period_ns
    sim.advance(period * 15)
    box = sim.truth().box
    if box is None:
        msg = "cannot calibrate: the target is not in view"
        raise ReplayError(msg)
    frames = []
    for _ in range(n_frames + 1):
        frames.append(decode_jpeg(encode_jpeg(sim.render())))
        sim.advance(period)
    threads = cv2.getNumThreads()
    cv2.setNumThreads(1)
    costs: dict[str, float] = {}
    try:
        for name in trackers:
            if name == "truth":
                costs[name] = 0.0
                continue
            costs[name] = _measure(name, frames, box)
    finally:
        cv2.setNumThreads(threads)
    return {
        "source": f"measured on {platform.node()} at "
        f"{time.strftime('%Y-%m-%dT%H:%M:%SZ', time.gmtime())}: median of {n_frames} "
        "updates on simulator frames, cv2.setNumThreads(1)",
        "costs_ms": costs,
        "overhead_ms": OVERHEAD_MS,
    }
