"""``rovlock dataset index/check`` on damaged and renamed recordings.

A damaged recording is listed by ``check`` (with or without a manifest) and refused by
``index``; a recording copied under another experiment's name
(``cp no-disturb-s-kcf.mcap with-disturb-l-mil.mcap``) is refused by ``index`` (nothing
written) and listed by ``check``.
"""

from __future__ import annotations

import shutil
from collections.abc import Callable
from pathlib import Path

import pytest

from lockctl.cli.main import main
from tests.support.damage import flipped, mid_chunk, spots


def _run(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


@pytest.fixture
def folder(clean: Callable[[str], Path], tmp_path: Path) -> Path:
    for name in ("no-disturb-s-kcf.mcap", "bubble-disturb-l-kcf.mcap"):
        shutil.copy(clean(name), tmp_path / name)
    return tmp_path


def test_check_without_a_manifest_lists_a_damaged_recording(
    folder: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    bad = folder / "bubble-disturb-l-kcf.mcap"
    flipped(bad, bad, spots(bad)["records"])
    code, out, _ = _run(capsys, "dataset", "check", str(folder))
    assert code == 1
    line = f"PROBLEM {bad.name}: damaged: chunk {mid_chunk(bad)} at byte"
    assert line in out and "CRC mismatch" in out
    assert not any("PROBLEM no-disturb-s-kcf.mcap: damaged" in ln for ln in out.splitlines())


def test_check_with_a_manifest_lists_damage_done_after_indexing(
    folder: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert _run(capsys, "dataset", "index", str(folder))[0] == 0
    assert _run(capsys, "dataset", "check", str(folder))[0] == 0
    bad = folder / "no-disturb-s-kcf.mcap"
    flipped(bad, bad, spots(bad)["header_records_length"])
    code, out, err = _run(capsys, "dataset", "check", str(folder))
    assert code == 1 and err == ""
    assert f"PROBLEM {bad.name}: damaged: chunk {mid_chunk(bad)} at byte" in out
    assert f"PROBLEM {bad.name}: sha256 differs" in out


def test_index_refuses_a_damaged_recording_once_and_writes_nothing(
    folder: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    bad = folder / "bubble-disturb-l-kcf.mcap"
    flipped(bad, bad, spots(bad)["records"])
    before = sorted(p.name for p in folder.iterdir())
    code, out, err = _run(capsys, "dataset", "index", str(folder))
    assert code == 1 and out == "" and len(err.strip().splitlines()) == 1, (out, err)
    assert f"{bad.name} is damaged: chunk {mid_chunk(bad)} at byte" in err
    assert "CRC mismatch" in err and "index refuses it" in err and "rovlock recover" in err
    assert sorted(p.name for p in folder.iterdir()) == before  # no manifest, no card


def test_a_recording_renamed_to_another_experiment_is_refused_and_listed(
    folder: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    shutil.copy(folder / "no-disturb-s-kcf.mcap", folder / "with-disturb-l-mil.mcap")
    code, out, err = _run(capsys, "dataset", "index", str(folder))
    assert code == 1 and out == "" and len(err.strip().splitlines()) == 1
    assert "with-disturb-l-mil.mcap: the name does not match its session metadata" in err
    assert "recorded as no-disturb-s-kcf.mcap" in err and "index refuses it" in err
    assert not (folder / "manifest.json").exists() and not (folder / "README.md").exists()
    code, out, _ = _run(capsys, "dataset", "check", str(folder))
    assert code == 1
    problem = next(ln for ln in out.splitlines() if ln.startswith("PROBLEM with-disturb-l-mil"))
    assert "disturbance 'with' (recorded: 'no')" in problem and "tracker 'mil'" in problem
    assert not any(
        ln.startswith("PROBLEM no-disturb-s-kcf.mcap: the name") for ln in out.splitlines()
    )


def test_a_copy_under_another_repeat_number_is_listed(
    folder: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    shutil.copy(folder / "no-disturb-s-kcf.mcap", folder / "no-disturb-s-kcf-r2.mcap")
    code, out, _ = _run(capsys, "dataset", "check", str(folder))
    assert code == 1
    assert (
        "PROBLEM no-disturb-s-kcf.mcap: the same bytes as no-disturb-s-kcf-r2.mcap" in out
        or "PROBLEM no-disturb-s-kcf-r2.mcap: the same bytes as no-disturb-s-kcf.mcap" in out
    )
