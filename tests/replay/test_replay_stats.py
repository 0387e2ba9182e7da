"""``rovlock replay`` over a folder of repeats (-rN): the unit is the recording; stats.csv,
comparisons.csv and ranking.md, rebuilt byte for byte by ``rovlock report``."""

from __future__ import annotations

from pathlib import Path

import pandas as pd
import pytest

from lockctl.cli.main import main
from tests.support.make_recording import make_recording


@pytest.fixture(scope="module")
def repeats(tmp_path_factory: pytest.TempPathFactory) -> Path:
    folder = tmp_path_factory.mktemp("repeats")
    for r, seed in ((1, 3), (2, 4), (3, 5)):  # three worlds: the -r1, -r2, -r3 of one cell
        name = "no-disturb-s-csrt" + (f"-r{r}" if r > 1 else "") + ".mcap"
        make_recording(folder, "csrt", n=14, seed=seed, name=name)
    return folder


def test_replay_of_repeats_writes_statistics(
    repeats: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "out"
    assert (
        main(
            [
                "replay",
                str(repeats),
                "--trackers",
                "csrt,mosse",
                "--pace",
                "every",
                "--jobs",
                "1",
                "--out",
                str(out),
                "--no-progress",
            ]
        )
        == 0
    )
    capsys.readouterr()
    stats = pd.read_csv(out / "stats.csv")
    assert stats[["experiment", "tracker", "runs"]].values.tolist() == [
        ["no-disturb-s", "mosse", 3],
        ["no-disturb-s", "csrt", 3],
        ["all", "mosse", 3],
        ["all", "csrt", 3],
    ]
    assert "true_position_error_m" not in stats.columns  # replay: no simulator figure
    comp = pd.read_csv(out / "comparisons.csv")
    pos = comp[(comp["metric"] == "median_position_error_px") & (comp["scope"] == "all")]
    assert pos[["tracker_a", "tracker_b"]].values.tolist() == [["mosse", "csrt"]]
    assert int(pos["pairs"].iloc[0]) == 3 - int(stats["fails"].max())  # paired by recording
    ranking = " ".join((out / "ranking.md").read_text().split())
    assert "the unit is the recording" in ranking and "Here: 3 repeats" in ranking
    assert "## no-disturb-s" in ranking and "## All experiments" in ranking
    row = next(ln for ln in (out / "table.md").read_text().splitlines() if "| no-disturb-s |" in ln)
    assert row.count("[") == 4 and "/3 FAIL)" in row  # median [low, high], fails/runs
    before = {
        n: (out / n).read_bytes()
        for n in ("stats.csv", "comparisons.csv", "ranking.md", "table.md", "table.tex")
    }
    for n in before:
        (out / n).unlink()
    assert main(["report", str(out)]) == 0
    assert {n: (out / n).read_bytes() for n in before} == before
    assert (out / "plots" / "no-disturb-s-intervals.png").stat().st_size > 0
