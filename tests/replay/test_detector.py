"""detector.csv and ranking.md's detector section: the stops classed by the truth, from
summary rows made by the bench's own builder (replay/bench/rows.py) and written by the
report (replay.report.stats_report.write_stats)."""

from __future__ import annotations

import math
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pandas as pd

from lockctl.geometry import Box
from replay.bench.rows import run_summary
from replay.report.results import write_stats
from replay.report.tables import build_summary

FPS = 30
N = 150
TRUTH = Box(260.0, 180.0, 120.0, 120.0)


def _row(tracker: str, seed: int, stop_box: Box | None) -> dict[str, object]:
    """A 5 s run whose tracker holds the true box, stopped at frame 60 on ``stop_box``."""
    k = np.arange(N + 1)
    locked = k <= 60 if stop_box is not None else np.ones(N + 1, bool)
    xs = np.where((k > 0) & locked, TRUTH.x, math.nan)
    df = pd.DataFrame(
        {
            "frame_seq": k,
            "stamp_ns": (k * 1e9 / FPS).astype(np.int64),
            "processed": (k > 0) & locked,
            "x": xs,
            "y": TRUTH.y,
            "w": TRUTH.w,
            "h": TRUTH.h,
            **{f"truth_{c}": getattr(TRUTH, c) for c in "xywh"},
            "truth_visible": True,
            "position_error_px": 0.0,
            "yaw_error_rad": 0.0,
            "true_position_error_m": 0.01,
            "true_yaw_error_rad": 0.0,
            "state": np.where(k <= 60, "locked", "lost")
            if stop_box is not None
            else np.full(N + 1, "locked"),
        }
    )
    if stop_box is not None:
        df.loc[60, ["x", "y", "w", "h"]] = tuple(stop_box)
    spec = SimpleNamespace(
        name=SimpleNamespace(
            filename=f"no-disturb-s-{tracker}-r{seed + 1}.mcap",
            stem=f"no-disturb-s-{tracker}-r{seed + 1}",
        ),
        disturbance="no",
        object="s",
        repeat=seed + 1,
        tracker=tracker,
        seed=seed,
        duration_s=5.0,
        cost_ms=1.0,
    )
    stop = (60, "tracker") if stop_box is not None else None
    return run_summary(spec, df, stop, 0, N + 1, FPS, TRUTH, (640.0, 480.0), stop).row()


def test_detector_csv_counts_false_and_right_stops(tmp_path: Path) -> None:
    rows = [
        _row("mosse", 0, TRUTH),  # stopped on a box that is the true box: false
        _row("mosse", 1, Box(TRUTH.x + 2, TRUTH.y, TRUTH.w, TRUTH.h)),  # IoU 0.97: false
        _row("mosse", 2, None),  # not stopped
        _row("tld", 0, Box(10.0, 10.0, 20.0, 20.0)),  # IoU 0: right
        _row("tld", 1, Box(TRUTH.x + 50, TRUTH.y, 40.0, 40.0)),  # inside, small: unclear
        _row("tld", 2, None),
    ]
    assert rows[0]["fail"] and not rows[0]["tracker_fail"]  # a system failure only
    assert rows[3]["tracker_fail"] and rows[3]["stop_class"] == "right"
    write_stats(tmp_path, build_summary(rows), plots=False)
    det = pd.read_csv(tmp_path / "detector.csv")
    det = det[det["experiment"] == "no-disturb-s"].set_index("tracker")
    assert det.loc["mosse", ["runs", "stops", "false", "right"]].tolist() == [3, 2, 2, 0]
    assert det.loc["tld", ["stops", "false", "right", "unclear"]].tolist() == [2, 0, 1, 1]
    assert det.loc["mosse", "false_stop_rate"] == 1.0
    assert 0 < det.loc["mosse", "false_stop_rate_ci_low"] < 1.0  # Wilson, 2 of 2
    assert det.loc["tld", "by_reason"] == "tracker 2 (1 right)"
    ranking = (tmp_path / "ranking.md").read_text()
    assert "## The failure detector against the truth" in ranking
    assert "| no-disturb-s | mosse | 3 | 2 | 0 | 2 | 0 | 0 | 100 %" in ranking


def test_no_detector_csv_without_truth_verdicts(tmp_path: Path) -> None:
    row = _row("kcf", 0, None) | {"verdict": "stop+error"}
    write_stats(tmp_path, build_summary([row]), plots=False)
    assert not (tmp_path / "detector.csv").exists()


def test_a_replay_with_reinit_counts_every_stop() -> None:
    """Through replay's own builder (replay/run_table.py): two stops in one run, one on
    a box at IoU 1 with the truth (false), one at IoU 0 (right)."""
    from replay.run_table import ROW_NAMES, columns
    from replay.run_table import run_summary as replay_summary

    rows = []
    t = tuple(TRUTH)
    for k in range(1, 91):
        box = t
        failure = ""
        if k == 30:
            failure = "tracker"  # MOSSE's flag on a good box
        if k == 60:
            box, failure = (10.0, 10.0, 20.0, 20.0), "jump"
        held = 30 < k < 36 or 60 < k < 66  # VOT: 5 frames skipped before re-initialising
        values = {
            "segment": 0,
            "frame_seq": k,
            "stamp_ns": int(k * 1e9 / FPS),
            "processed": not held,
            "counted": not held,
            "reinit": k in (36, 66),
            "tracker_ok": failure != "tracker",
            "ok": failure == "",
            "failure": failure,
            **dict(zip("xywh", (math.nan,) * 4 if held else box, strict=True)),
            **{f"ref_{c}": v for c, v in zip("xywh", t, strict=True)},
            **{f"live_{c}": math.nan for c in "xywh"},
            "live_ok": False,
            **{f"truth_{c}": v for c, v in zip("xywh", t, strict=True)},
            "yaw_error_rad": 0.0,
            "update_ms": 1.0,
        }
        rows.append(tuple(values[n] for n in ROW_NAMES))
    log = SimpleNamespace(
        truth={1: True},
        segments=[object()],
        acq_fields={"disturbance": "no", "object": "s", "repeat": 1},
        truncated=False,
    )
    ident = {
        "recording": "no-disturb-s-truth.mcap",
        "acquisition": "no-disturb-s-truth",
        "experiment": "no-disturb-s",
        "recorded_tracker": "truth",
        "tracker": "mosse",
        "pace": "every",
    }
    failures = [(30, "tracker"), (60, "jump")]
    row = replay_summary(log, ident, columns(rows), failures=failures, notes=[], reinit=True).row()
    assert row["stops"] == 2 and row["stops_false"] == 1 and row["stops_right"] == 1
    assert row["stop_class"] == "false" and row["fail_reason"] == "tracker"
    det = pd.DataFrame([row]).pipe(build_summary)
    from replay.report.detector import detector_table

    table = detector_table(det).set_index("experiment")
    assert table.loc["no-disturb-s", ["stops", "false", "right"]].tolist() == [2, 1, 1]
