"""``rovlock recover`` on a ``.part`` cut or damaged inside its session metadata: it exits
non-zero and writes nothing (never exit 0 with a file ``rovlock info`` then refuses)."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import pytest

from lockctl.cli.main import main
from tests.support.damage import flipped, mid_chunk, spots, summary


def _session_meta(path: Path):
    return next(m for m in summary(path).metadata_indexes if m.name == "rovlock.session")


@pytest.mark.parametrize("how", ["cut", "flipped"])
def test_recover_refuses_a_part_whose_session_metadata_is_lost(
    clean: Callable[[str], Path], tmp_path: Path, how: str, capsys: pytest.CaptureFixture[str]
) -> None:
    src = clean("no-disturb-s-kcf.mcap")
    part = tmp_path / "no-disturb-s-kcf.mcap.part"
    if how == "cut":
        meta = _session_meta(src)
        part.write_bytes(src.read_bytes()[: meta.offset + meta.length // 2])
    else:  # a byte of the metadata's JSON: MCAP metadata has no CRC, its form shows it.
        # Zeroed, as a bad sector would: JSON allows no raw control character anywhere,
        # while a "}" in the middle may land inside a key or a string and leave valid JSON
        # (it did, in "max_patch_size" of the tracker's parameters, a free-form mapping)
        data = bytearray(src.read_bytes())
        data[spots(src)["session_metadata"]] = 0
        part.write_bytes(bytes(data[: len(data) * 2 // 3]))
    code = main(["recover", str(part)])
    out, err = capsys.readouterr()
    assert code == 1 and out == "" and len(err.strip().splitlines()) == 1
    assert "rovlock.session metadata cannot be salvaged" in err and "no file written" in err
    assert sorted(p.name for p in tmp_path.iterdir()) == [part.name]  # nothing left behind


def test_recover_of_a_part_cut_after_its_metadata_gives_a_file_info_reads(
    clean: Callable[[str], Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    src = clean("no-disturb-s-kcf.mcap")
    meta = _session_meta(src)
    part = tmp_path / "no-disturb-s-kcf.mcap.part"
    part.write_bytes(src.read_bytes()[: meta.offset + meta.length + 3])
    assert main(["recover", str(part)]) == 0
    assert main(["info", str(tmp_path / "no-disturb-s-kcf.mcap")]) == 0
    assert "0 messages" in capsys.readouterr().out


def test_recover_skips_a_damaged_chunk_and_info_says_what_was_left_out(
    clean: Callable[[str], Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    src = clean("no-disturb-s-kcf.mcap")
    part = flipped(src, tmp_path / "no-disturb-s-kcf.mcap.part", spots(src)["records"])
    assert main(["recover", str(part)]) == 0
    n = mid_chunk(src)
    assert f"skipped damaged chunk {n} " in capsys.readouterr().out
    assert main(["info", str(tmp_path / "no-disturb-s-kcf.mcap")]) == 0
    assert f"left out   damaged chunk {n} " in capsys.readouterr().out
