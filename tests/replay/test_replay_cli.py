"""`rovlock replay` and `rovlock report` end to end, and their one-line errors."""

from __future__ import annotations

import json
import shutil
from collections.abc import Callable
from pathlib import Path

import pandas as pd
import pytest

from lockctl.cli.main import main
from lockctl.trackers.opencv import TRACKER_NAMES
from replay.report.tables import SUMMARY_COLUMNS

REQUIRED = [
    "recording",
    "acquisition",
    "recorded_tracker",
    "tracker",
    "pace",
    "frames",
    "processed",
    "median_position_error_px",
    "median_yaw_error_rad",
    "fail",
    "fps",
    "fidelity",
]


def test_replay_all_seven_then_report(
    recording: Callable[..., Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    recs = tmp_path / "recs"
    recs.mkdir()
    shutil.copy(recording("csrt", n=16), recs)
    shutil.copy(recording("kcf", n=16, scenario="fail", disturbance="with"), recs)
    out = tmp_path / "out"
    rc = main(
        [
            "replay",
            str(recs),
            "--trackers",
            "all",
            "--jobs",
            "2",
            "--out",
            str(out),
            "--no-progress",
        ]
    )
    text = capsys.readouterr().out
    assert rc == 0
    summary = pd.read_csv(out / "summary.csv")
    assert set(REQUIRED) <= set(summary.columns)
    assert len(summary) == 2 * len(TRACKER_NAMES)
    assert sorted(set(summary["tracker"])) == sorted(TRACKER_NAMES)
    js = json.loads((out / "summary.json").read_text())
    assert len(js) == len(summary) and set(SUMMARY_COLUMNS) <= set(js[0])
    failed = summary[
        (summary["tracker"] == "kcf") & (summary["acquisition"] == "with-disturb-s-kcf")
    ]
    assert bool(failed["fail"].iloc[0])
    own = summary[summary["tracker"] == summary["recorded_tracker"]]
    assert (own["fidelity"] == 100.0).all() and len(own) == 2
    md = (out / "table.md").read_text()
    for name in TRACKER_NAMES:
        assert f" {name} " in md.splitlines()[4]
    assert "| no-disturb-s |" in md and "| with-disturb-s |" in md and "**FAIL**" in md
    assert "FAIL" in (out / "table.tex").read_text()
    assert md in text
    plots = sorted(p.name for p in (out / "plots").glob("*.png"))
    assert plots == [
        "all-intervals.png",
        "no-disturb-s-intervals.png",
        "no-disturb-s.png",
        "with-disturb-s-intervals.png",
        "with-disturb-s.png",
    ]
    frames = sorted((out / "frames").glob("*.parquet"))
    assert len(frames) == len(summary)
    df = pd.read_parquet(frames[0])
    for col in (
        "frame_seq",
        "x",
        "ok",
        "dx",
        "dy",
        "ds",
        "position_error_px",
        "yaw_error_rad",
        "iou_live",
        "iou_truth",
        "update_ms",
    ):
        assert col in df.columns
    meta = json.loads((out / "replay.json").read_text())
    assert meta["pace"] == "recorded" and meta["criterion"]["hold_s"] == 3.0

    table = (out / "table.md").read_bytes()
    (out / "table.md").unlink()
    (out / "table.tex").unlink()
    shutil.rmtree(out / "plots")
    assert main(["report", str(out)]) == 0
    assert (out / "table.md").read_bytes() == table
    assert sorted(p.name for p in (out / "plots").glob("*.png")) == plots


def _one_line_error(capsys: pytest.CaptureFixture[str], argv: list[str], needle: str) -> None:
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1, err
    assert needle in err and "Traceback" not in err


def test_bad_paths_and_trackers(
    recording: Callable[..., Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    good = str(recording("mosse"))
    out = str(tmp_path / "out")
    _one_line_error(capsys, ["replay", str(tmp_path / "nope.mcap"), "--out", out], "no such file")
    _one_line_error(
        capsys, ["replay", good, "--trackers", "csrt,foo", "--out", out], "unknown tracker 'foo'"
    )
    (tmp_path / "empty").mkdir()
    _one_line_error(capsys, ["replay", str(tmp_path / "empty"), "--out", out], "no recordings")
    junk = tmp_path / "junk.mcap"
    junk.write_bytes(b"\x89MCAP0\r\n garbage")
    _one_line_error(capsys, ["replay", str(junk), "--out", out], "junk.mcap")
    _one_line_error(capsys, ["replay", good, "--jobs", "0", "--out", out], "--jobs")
    _one_line_error(
        capsys, ["replay", good, "--scheduler", "tcp://127.0.0.1:1", "--out", out], "--engine dask"
    )
    _one_line_error(capsys, ["report", str(tmp_path / "empty")], "not a replay results folder")
    _one_line_error(capsys, ["report", str(tmp_path / "missing")], "no such folder")
    assert not (tmp_path / "out" / "summary.csv").exists()


def test_folder_skips_unreadable_files_with_a_note(
    recording: Callable[..., Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    recs = tmp_path / "recs"
    recs.mkdir()
    shutil.copy(recording("mosse"), recs)
    (recs / "broken.mcap").write_bytes(b"nothing")
    out = tmp_path / "out"
    assert (
        main(
            [
                "replay",
                str(recs),
                "--trackers",
                "recorded",
                "--jobs",
                "1",
                "--out",
                str(out),
                "--no-progress",
                "--pace",
                "every",
            ]
        )
        == 0
    )
    err = capsys.readouterr().err
    assert "skipped broken.mcap" in err
    summary = pd.read_csv(out / "summary.csv")
    assert list(summary["tracker"]) == ["mosse"] and list(summary["pace"]) == ["every"]
    assert (recs / "broken.mcap").read_bytes() == b"nothing"  # never touched


def test_criterion_options_and_realtime(
    recording: Callable[..., Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "out"
    path = recording("kcf", n=16, scenario="fail", disturbance="with")
    assert (
        main(
            [
                "replay",
                str(path),
                "--trackers",
                "kcf",
                "--pace",
                "realtime",
                "--reinit",
                "--error-bound",
                "0.1",
                "--hold",
                "0.5",
                "--jobs",
                "1",
                "--out",
                str(out),
                "--no-progress",
            ]
        )
        == 0
    )
    meta = json.loads((out / "replay.json").read_text())
    assert meta["criterion"]["reinit"] is True
    assert (meta["criterion"]["error_bound"], meta["criterion"]["hold_s"]) == (0.1, 0.5)
    row = pd.read_csv(out / "summary.csv").iloc[0]
    assert row["pace"] == "realtime" and bool(row["reinit"]) and row["failures"] >= 1
    assert "with-disturb-s" in capsys.readouterr().out
    _one_line_error(
        capsys, ["replay", str(path), "--error-bound", "-1", "--out", str(out)], "--error-bound"
    )


def test_partial_fail_marks_in_plots(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    from replay.report import plots

    summary = pd.DataFrame(
        {
            "experiment": ["e", "e", "e"],
            "tracker": ["kcf", "kcf", "csrt"],
            "fail": [True, False, True],
        }
    )
    frames = pd.DataFrame(
        {
            "experiment": "e",
            "tracker": ["kcf", "csrt"] * 5,
            "position_error_px": range(10),
            "yaw_error_rad": 0.0,
        }
    )
    seen: dict[str, object] = {}
    real = plots.plot_experiment

    def spy(fr: pd.DataFrame, failed: object, exp: str, path: Path) -> Path:
        seen[exp] = failed
        return real(fr, failed, exp, path)  # type: ignore[arg-type]

    monkeypatch.setattr(plots, "plot_experiment", spy)
    written = plots.write_plots(frames, summary, tmp_path)
    assert seen["e"] == {"kcf": "1/2 FAIL", "csrt": "FAIL"}
    assert [p.name for p in written] == ["e.png"] and written[0].stat().st_size > 1000
