"""`rovlock report DIR` checks the saved summary before it writes anything: a foreign or
hand-edited summary is one line and exit 2, and the good table.md/table.tex stay."""

from __future__ import annotations

import json
import math
import shutil
import subprocess
from collections.abc import Callable
from pathlib import Path

import pytest

from lockctl.cli.main import main
from tests.support.export_recordings import write_recording
from tests.support.fault_helpers import one_line, rovlock


@pytest.fixture(scope="module")
def results(tmp_path_factory: pytest.TempPathFactory) -> Path:
    rec = write_recording(tmp_path_factory.mktemp("src"), frames=60)
    out = tmp_path_factory.mktemp("res") / "results"
    res = rovlock(
        "replay",
        str(rec),
        "--trackers",
        "mosse,kcf",
        "--jobs",
        "1",
        "--no-progress",
        "--out",
        str(out),
    )
    assert res.returncode == 0, res.stderr
    return out


def _csv_only(edit: Callable[[list[str]], list[str]]) -> Callable[[Path], None]:
    def apply(folder: Path) -> None:
        (folder / "summary.json").unlink()
        csv = folder / "summary.csv"
        csv.write_text("\n".join(edit(csv.read_text().splitlines())) + "\n")

    return apply


def _json(doc: object) -> Callable[[Path], None]:
    def apply(folder: Path) -> None:
        (folder / "summary.json").write_text(json.dumps(doc))

    return apply


def _rows(edit: Callable[[list[dict]], str]) -> Callable[[Path], None]:
    """An edit of summary.json's rows; ``edit`` returns the new text (JSON as Python's
    json module writes it: ``Infinity`` and ``NaN`` included)."""

    def apply(folder: Path) -> None:
        rows = json.loads((folder / "summary.json").read_text())
        (folder / "summary.json").write_text(edit(rows))

    return apply


def _set(i: int, col: str, value: float) -> Callable[[list[dict]], str]:
    def edit(rows: list[dict]) -> str:
        rows[i][col] = value
        return json.dumps(rows)

    return edit


EDITS = {
    "summary.json: a negative error": (
        _rows(_set(1, "median_position_error_px", -5.0)),
        "run 2: median_position_error_px is -5.0, expected a finite number >= 0",
    ),
    "summary.json: an infinite error": (
        _rows(_set(0, "median_yaw_error_rad", math.inf)),
        "median_yaw_error_rad is inf, expected a finite number >= 0",
    ),
    "summary.json: a negative error in another error column": (
        _rows(_set(0, "p95_position_error_px", -1.0)),
        "p95_position_error_px is -1.0",
    ),
    "summary.json: a run listed twice": (
        _rows(lambda rows: json.dumps([*rows, rows[0]])),
        "is run 1 again",
    ),
    "foreign summary.json (an object)": (_json({"name": "x", "v": 3}), "not a rovlock summary"),
    "foreign summary.json (other rows)": (_json([{"foo": 1}]), "not a rovlock summary"),
    "empty summary.json": (_json([]), "not a rovlock summary"),
    "summary.json with a text error": (
        None,
        "median_position_error_px is 'n/a', expected a number",
    ),
    "csv: a renamed column": (
        _csv_only(lambda ls: [ls[0].replace("experiment,", "exp,"), *ls[1:]]),
        "has no experiment",
    ),
    "csv: only the header left": (_csv_only(lambda ls: ls[:1]), "not a rovlock summary"),
    "csv: a tracker cell emptied": (
        _csv_only(lambda ls: [ls[0], ls[1].replace(",mosse,", ",,"), *ls[2:]]),
        "is empty",
    ),
    "csv: fail edited to maybe": (
        _csv_only(
            lambda ls: [
                ls[0],
                *(x.replace(",True,", ",maybe,").replace(",False,", ",maybe,") for x in ls[1:]),
            ]
        ),
        "fail is 'maybe'",
    ),
}


def _text_error(folder: Path) -> None:
    rows = json.loads((folder / "summary.json").read_text())
    rows[0]["median_position_error_px"] = "n/a"
    (folder / "summary.json").write_text(json.dumps(rows))


@pytest.mark.parametrize("case", sorted(EDITS))
def test_a_bad_summary_is_refused_before_writing(
    case: str, results: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    folder = tmp_path / "results"
    shutil.copytree(results, folder)
    edit, text = EDITS[case]
    (edit or _text_error)(folder)
    before = {p: (folder / p).read_bytes() for p in ("table.md", "table.tex")}
    plots = sorted((folder / "plots").iterdir())
    status = main(["report", str(folder)])  # in process: the same code as the command
    err = capsys.readouterr().err
    one_line(subprocess.CompletedProcess([], status, "", err), 2, text)
    assert {p: (folder / p).read_bytes() for p in before} == before
    assert sorted((folder / "plots").iterdir()) == plots
    assert not [p for p in folder.iterdir() if p.name.startswith(".")]


def test_a_good_summary_rebuilds_the_same_table(results: Path, tmp_path: Path) -> None:
    folder = tmp_path / "results"
    shutil.copytree(results, folder)
    table = (folder / "table.md").read_text()
    (folder / "table.md").unlink()
    assert main(["report", str(folder)]) == 0
    assert (folder / "table.md").read_text() == table
    (folder / "summary.json").unlink()  # the CSV alone gives the same table
    assert main(["report", str(folder)]) == 0
    assert (folder / "table.md").read_text() == table


def test_missing_per_frame_results_leave_no_stale_box_plot(results: Path, tmp_path: Path) -> None:
    folder = tmp_path / "results"
    shutil.copytree(results, folder)
    boxes = [p for p in (folder / "plots").glob("*.png") if "intervals" not in p.name]
    assert boxes  # the experiment's box plot, drawn from frames/*.parquet
    parquet = sorted((folder / "frames").glob("*.parquet"))
    parquet[0].unlink()  # one run's per-frame results gone
    res = rovlock("report", str(folder))
    assert res.returncode == 0, res.stderr
    assert "per-frame results missing" in res.stderr and "no box plot" in res.stderr
    assert not any(p.exists() for p in boxes)  # not kept as if it had been rebuilt
    for p in parquet[1:]:
        p.unlink()
    res = rovlock("report", str(folder))
    assert res.returncode == 0 and "per-frame results missing" in res.stderr
    assert (folder / "table.md").exists() and (folder / "stats.csv").exists()
