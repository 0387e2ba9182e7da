"""Shared by the tracking-sequence tests: recordings, the CLI, the replays' outputs."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from lockctl.cli.main import main
from tests.support.make_recording import Scene, make_recording, make_sim_recording

#: deterministic trackers: the same frames give the same boxes, bit for bit
__all__ = ["Scene", "main"]
TRACKERS = "csrt,kcf"


def sim_recording(folder: Path) -> Path:
    """A closed-loop session on the simulator (Lockstep, JPEG, the true box per frame),
    locked on the lock frame's true box: what a sequence's first ground-truth line is."""
    return make_sim_recording(folder, "csrt", n=45, disturbance="with", lock_on_truth=True)


def scene_recording(folder: Path, **kw: Any) -> Path:
    return make_recording(folder, "kcf", n=30, lock_on_truth=True, **kw)


def rovlock(*argv: object) -> int:
    return main([str(a) for a in argv])


def replay(paths: list[Path], out: Path, results_format: str | None = None) -> pd.DataFrame:
    """``rovlock replay PATHS --pace every`` with the deterministic trackers; the summary."""
    extra = ["--results-format", results_format] if results_format else []
    argv = [*paths, "--trackers", TRACKERS, "--pace", "every", "--jobs", "1", "--out", out]
    assert rovlock("replay", *argv, "--no-progress", *extra) == 0
    return pd.read_csv(out / "summary.csv")


def frames(out: Path, tracker: str) -> pd.DataFrame:
    """The per-frame table of one tracker's run in a replay folder (one recording)."""
    (path,) = sorted((out / "frames").glob(f"*.{tracker}.*.parquet"))
    return pd.read_parquet(path)


def boxes(table: pd.DataFrame, prefix: str = "") -> np.ndarray:
    return table[[prefix + k for k in "xywh"]].to_numpy(dtype=float)


def files_in(folder: Path) -> list[Path]:
    return sorted(p for p in folder.rglob("*") if p.is_file()) if folder.exists() else []
