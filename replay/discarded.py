"""Runs the operator discarded on the campaign's verdict card stay out of reports.

A discarded run stays on disk; the plan file of its folder (recorder/plan.py) flags it.
``rovlock replay FOLDER`` leaves such recordings out (with a note), and ``rovlock report
DIR`` leaves their rows out of the table, plots and statistics, unless
``--include-discarded``.  ``rovlock dataset index`` lists them with ``discarded`` true.
"""

from __future__ import annotations

import json
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import pandas as pd

from recorder.errors import RecorderError
from recorder.plan import discarded_files
from replay.errors import ReplayError


def discarded_in(folder: Path) -> set[str]:
    """File names of ``folder`` its plan marks discarded; a plan that does not read is a
    ReplayError (a report must not silently include what the operator threw out)."""
    try:
        return discarded_files(folder)
    except RecorderError as exc:
        raise ReplayError(str(exc)) from None


def split_discarded(files: Iterable[Path]) -> tuple[list[Path], list[Path]]:
    """(kept, discarded) of ``files``, by the plan of each one's folder."""
    cache: dict[Path, set[str]] = {}
    kept: list[Path] = []
    thrown: list[Path] = []
    for f in files:
        folder = f.parent
        if folder not in cache:
            cache[folder] = discarded_in(folder)
        (thrown if f.name in cache[folder] else kept).append(f)
    return kept, thrown


def _recording_folders(out_dir: Path) -> list[Path]:
    """Where the recordings of a results folder are: those replay.json lists, and the
    folder itself (rovlock bench writes its recordings beside its results)."""
    folders = [out_dir]
    try:
        meta: dict[str, Any] = json.loads((out_dir / "replay.json").read_text(encoding="utf-8"))
    except (OSError, ValueError):
        meta = {}
    recs = meta.get("recordings") if isinstance(meta, dict) else None
    for r in recs if isinstance(recs, list) else []:
        if isinstance(r, str):
            folders.append(Path(r).parent)
    return list(dict.fromkeys(folders))


def discarded_names(out_dir: Path) -> set[str]:
    """The recording names (as the summary's ``recording`` column has them) discarded in
    the folders the results of ``out_dir`` came from."""
    names: set[str] = set()
    for folder in _recording_folders(out_dir):
        if folder.is_dir():
            names |= discarded_in(folder)
    return names


def drop_discarded(
    out_dir: Path, summary: pd.DataFrame, frames: pd.DataFrame
) -> tuple[pd.DataFrame, pd.DataFrame, list[str]]:
    """The summary and per-frame results without discarded runs, and the names left out."""
    names = discarded_names(out_dir)
    if not names or summary.empty:
        return summary, frames, []
    gone = sorted(set(summary["recording"].astype(str)) & names)
    if not gone:
        return summary, frames, []
    keep = ~summary["recording"].astype(str).isin(gone)
    if "recording" in frames.columns:
        frames = frames[~frames["recording"].astype(str).isin(gone)]
    if not keep.any():
        msg = (
            f"{out_dir}: every run in it was discarded on its verdict card "
            "(--include-discarded reports them)"
        )
        raise ReplayError(msg)
    return summary[keep].reset_index(drop=True), frames.reset_index(drop=True), gone
