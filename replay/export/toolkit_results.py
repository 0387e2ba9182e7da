"""``rovlock replay --results-format got10k|otb``: each run's boxes in the toolkits' layout.

The GOT-10k toolkit (``got10k`` on the package index) reads results from
``RESULT_DIR/GOT-10k/TRACKER/SEQ/SEQ_001.txt`` (and ``SEQ_time.txt``) and, for OTB,
``RESULT_DIR/OTB2015/TRACKER/SEQ.txt`` (and ``times/SEQ_time.txt``).  A replay writes
them under ``OUT/results/``, so that ``ExperimentGOT10k(ROOT, subset="val",
result_dir="OUT/results").report([TRACKER])`` (and ``ExperimentOTB``'s) computes its
curves from rovlock's replays.

A sequence is one lock segment, named as ``rovlock export --to got10k|otb|lasot`` names
it (``replay.export.seq_export.sequence_name``; an imported recording: its source
sequence's name), so results line up frame for frame with an exported or imported
dataset.  Line 1 is the lock's box (the toolkits replace it with the ground truth, or
leave it out), then one ``x,y,w,h`` line for each frame of the segment.  A frame without
a box (the run failed and stopped, or it was not processed) is ``nan,nan,nan,nan`` for
OTB (its report scores it IoU 0 and a miss) and ``0,0,0,0`` for GOT-10k (whose average
overlap cannot take a NaN: IoU 0 too).  Times are the tracker's update, seconds (0 for
the init frame, which the toolkits leave out; ``nan`` where nothing ran).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from replay.errors import ReplayError
from replay.export.seq_formats import RESULTS_FORMATS, number
from replay.source import load_session_cached

#: the folder under a replay's OUT that holds the toolkits' results
RESULTS_DIR = "results"
#: the toolkits' own subfolder of their result_dir
TOOLKIT_DIR = {"got10k": "GOT-10k", "otb": "OTB2015"}
#: a frame without a box, per format
NO_BOX = {"got10k": "0,0,0,0", "otb": "nan,nan,nan,nan"}


def check_format(fmt: str | None) -> None:
    if fmt is not None and fmt not in RESULTS_FORMATS:
        msg = f"unknown --results-format {fmt!r} (choose from {', '.join(RESULTS_FORMATS)})"
        raise ReplayError(msg)


def old_results(out: Path) -> list[Path]:
    """Toolkit results of an earlier replay into ``out`` (relative paths): replaced."""
    base = out / RESULTS_DIR
    if not base.is_dir():
        return []
    return [p.relative_to(out) for p in base.rglob("*.txt")]


def result_files(root: Path, fmt: str, tracker: str, seq: str) -> tuple[Path, Path]:
    """(boxes file, times file) of one tracker on one sequence, under ``root``."""
    base = root / RESULTS_DIR / TOOLKIT_DIR[fmt] / tracker
    if fmt == "got10k":
        return base / seq / f"{seq}_001.txt", base / seq / f"{seq}_time.txt"
    return base / f"{seq}.txt", base / "times" / f"{seq}_time.txt"


def _line(box: np.ndarray, fmt: str) -> str:
    if not np.isfinite(box).all():
        return NO_BOX[fmt]
    return ",".join(number(float(v)) for v in box)


def write_results(root: Path, runs: list[tuple[str, Any]], fmt: str) -> list[Path]:
    """The toolkit files of every run in ``runs`` ((recording path, RunResult with its
    ``row`` and ``frames``)), one per lock segment, under ``root``; the paths written."""
    from replay.export.seq_export import sequence_name

    written: list[Path] = []
    seen: set[Path] = set()
    for path, res in runs:
        row, frames = res.row, res.frames
        log = load_session_cached(path)
        tracker = str(row["tracker"]).replace(":", "_").replace("/", "_")
        for seg in log.segments:
            seq = sequence_name(log, seg.index)
            rows = frames[frames["segment"] == seg.index] if len(frames) else frames
            boxes = [np.array(seg.roi, dtype=float)]
            boxes += [rows[list("xywh")].to_numpy(dtype=float)[i] for i in range(len(rows))]
            times = [0.0] + [
                v / 1e3 if math.isfinite(v) else math.nan
                for v in rows["update_ms"].to_numpy(dtype=float)
            ]
            box_file, time_file = result_files(root, fmt, tracker, seq)
            if box_file in seen:
                msg = f"two runs of {tracker} write {box_file.name}: replay them separately"
                raise ReplayError(msg)
            seen.add(box_file)
            box_file.parent.mkdir(parents=True, exist_ok=True)
            time_file.parent.mkdir(parents=True, exist_ok=True)
            box_file.write_text("".join(_line(b, fmt) + "\n" for b in boxes), encoding="utf-8")
            lines = "".join(f"{t:.9f}\n" if math.isfinite(t) else "nan\n" for t in times)
            time_file.write_text(lines, encoding="utf-8")
            written += [box_file, time_file]
    return written
