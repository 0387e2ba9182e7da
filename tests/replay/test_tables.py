"""The summary, the paper's table, the box plots and `rovlock report`'s rebuild."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from replay.errors import ReplayError
from replay.report import results, tables

TRACKERS = ["csrt", "kcf", "mosse"]
EXPERIMENTS = ["with-disturb-s", "no-disturb-l", "no-disturb-s"]


def _rows() -> list[dict]:
    rows = []
    for e, exp in enumerate(EXPERIMENTS):
        for t, trk in enumerate(TRACKERS):
            rows.append(
                {
                    "recording": f"{exp}-csrt.mcap",
                    "acquisition": f"{exp}-csrt",
                    "experiment": exp,
                    "tracker": trk,
                    "pace": "recorded",
                    "median_position_error_px": 10.0 * (t + 1) + e,
                    "median_yaw_error_rad": 0.01 * (t + 1),
                    "fail": trk == "kcf" and exp == "with-disturb-s",
                    "fps": 100.0,
                }
            )
    return rows


def _frames(rows: list[dict]) -> pd.DataFrame:
    parts = []
    for r in rows:
        n = 20
        parts.append(
            pd.DataFrame(
                {
                    "experiment": r["experiment"],
                    "tracker": r["tracker"],
                    "processed": np.arange(n) % 2 == 0,
                    "position_error_px": np.linspace(0, r["median_position_error_px"] * 2, n),
                    "yaw_error_rad": np.linspace(-0.1, 0.1, n),
                }
            )
        )
    return pd.concat(parts, ignore_index=True)


def test_summary_has_every_column_and_order() -> None:
    df = tables.build_summary(list(reversed(_rows())))
    assert list(df.columns[: len(tables.SUMMARY_COLUMNS)]) == list(tables.SUMMARY_COLUMNS)
    assert list(df.columns[-len(tables.TIMING_COLUMNS) :]) == list(tables.TIMING_COLUMNS)
    first = df[df["recording"] == df["recording"].iloc[0]]
    assert list(first["tracker"]) == ["mosse", "kcf", "csrt"]  # the paper's tracker order
    assert "fps" not in tables.deterministic_part(df).columns


def test_paper_table_cells_average_and_fail() -> None:
    summary = tables.build_summary(_rows())
    table = tables.paper_table(summary)
    assert table.experiments == ["no-disturb-s", "with-disturb-s", "no-disturb-l"]
    assert table.trackers == ["mosse", "kcf", "csrt"]
    assert table.cells[("with-disturb-s", "kcf")].all_failed
    assert table.cells[("no-disturb-s", "csrt")].position_px == pytest.approx(12.0)
    # average over the runs that did not fail: kcf has e = 2 and 1 left
    assert table.average["kcf"].position_px == pytest.approx(20 + 1.5)
    assert table.average["kcf"].failed == 1
    md = tables.to_markdown(table)
    assert "| with-disturb-s | 30.0 / 0.030 | **FAIL** | 10.0 / 0.010 |" in md
    assert "| failed runs | 0/3 | 1/3 | 0/3 |" in md
    tex = tables.to_latex(table)
    assert r"\multicolumn{2}{c}{FAIL}" in tex
    assert tex.count(r"\\") >= len(EXPERIMENTS) + 3


def test_partly_failed_cell_says_how_many() -> None:
    rows = _rows()
    extra = dict(rows[0], recording="again.mcap", fail=True)
    table = tables.paper_table(tables.build_summary([*rows, extra]))
    cell = table.cells[(rows[0]["experiment"], rows[0]["tracker"])]
    assert (cell.runs, cell.failed, cell.all_failed) == (2, 1, False)
    assert "(1/2 FAIL)" in tables.to_markdown(table)
    assert r"$^\dagger$" in tables.to_latex(table)


def test_write_and_rebuild_report(tmp_path: Path) -> None:
    rows = _rows()
    summary = tables.build_summary(rows)
    frames = _frames(rows)
    results.write_summary(summary, tmp_path, {"pace": "recorded"})
    results.write_frames(frames, results.frames_path(tmp_path, "all", "x", "recorded"))
    written = results.write_report(tmp_path, summary, frames)
    pngs = sorted(p.name for p in written if p.suffix == ".png")
    assert pngs == sorted(
        [
            *(f"{e}.png" for e in EXPERIMENTS),
            "all-intervals.png",
            *(f"{e}-intervals.png" for e in EXPERIMENTS),
        ]
    )
    assert {"stats.csv", "comparisons.csv", "ranking.md"} <= {p.name for p in written}
    for p in written:
        assert p.stat().st_size > 0
    first = {p.name: p.read_bytes() for p in written if p.suffix != ".png"}
    for p in written:
        p.unlink()
    again = results.rebuild_report(tmp_path)
    assert {p.name: p.read_bytes() for p in again if p.suffix != ".png"} == first
    assert sorted(p.name for p in again if p.suffix == ".png") == pngs
    back = results.read_summary(tmp_path)
    assert len(back) == len(rows)
    js = json.loads((tmp_path / "summary.json").read_text())
    assert all(set(tables.SUMMARY_COLUMNS) <= set(r) for r in js)
    assert js[0]["note"] is None  # NaN/NA written as null, valid JSON


def test_report_on_a_folder_without_results(tmp_path: Path) -> None:
    with pytest.raises(ReplayError, match="not a replay results folder"):
        results.rebuild_report(tmp_path)
    with pytest.raises(ReplayError, match="no such folder"):
        results.rebuild_report(tmp_path / "missing")
    (tmp_path / "summary.json").write_text("{not json")
    with pytest.raises(ReplayError, match="cannot read"):
        results.rebuild_report(tmp_path)


def test_empty_summary_gives_empty_table() -> None:
    table = tables.paper_table(tables.build_summary([]))
    assert table.experiments == [] and table.trackers == []
    assert "| experiment |" in tables.to_markdown(table)
