"""``rovlock replay`` of a damaged recording: the damaged frames are left out (never
decoded from corrupt bytes), the run is marked (``damaged`` in summary.csv/json, a line
under the table) and a damaged lock_start is never "nothing was locked"."""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path

import pandas as pd
import pytest

from lockctl.cli.main import main
from replay.source import load_session
from tests.support.damage import chunks, flipped, mid_chunk, spots


def _replay(path: Path, out: Path, capsys: pytest.CaptureFixture[str]) -> tuple[int, str, str]:
    code = main(
        [
            "replay",
            str(path),
            "--trackers",
            "recorded",
            "--jobs",
            "1",
            "--out",
            str(out),
            "--no-progress",
        ]
    )
    o, e = capsys.readouterr()
    return code, o, e


@pytest.mark.parametrize("spot", ["records", "header_compression_length"])
def test_replay_marks_a_damaged_run_and_leaves_the_damaged_frames_out(
    clean: Callable[[str], Path],
    tmp_path: Path,
    spot: str,
    capsys: pytest.CaptureFixture[str],
) -> None:
    src = clean("no-disturb-s-kcf.mcap")
    code, _, _ = _replay(src, tmp_path / "good", capsys)
    good = json.loads((tmp_path / "good" / "summary.json").read_text())[0]
    assert code == 0 and not good["damaged"] and good["fidelity"] == 100.0
    bad = flipped(src, tmp_path / src.name, spots(src)[spot])
    code, out, err = _replay(bad, tmp_path / "bad", capsys)
    assert code == 0 and "internal error" not in err
    row = json.loads((tmp_path / "bad" / "summary.json").read_text())[0]
    n = mid_chunk(src)
    assert f"chunk {n} at byte" in row["damaged"] and "DAMAGED" in row["note"]
    assert pd.read_csv(tmp_path / "bad" / "summary.csv")["damaged"].str.contains("chunk").all()
    assert "DAMAGED recordings" in out and f"chunk {n} at byte" in out  # under the table
    assert f"DAMAGED chunk {n}" in err  # and a note while replaying
    # the frames of the damaged chunk were not replayed: fewer frames, no corrupt decode
    frames = pd.read_parquet(next((tmp_path / "bad" / "frames").glob("*.parquet")))
    mid = chunks(src)[n]
    inside = frames["stamp_ns"].between(mid.message_start_time, mid.message_end_time)
    assert row["frames"] < good["frames"] and not frames[inside]["processed"].any()
    (tmp_path / "bad" / "table.md").unlink()  # rovlock report keeps the mark
    assert main(["report", str(tmp_path / "bad")]) == 0
    assert f"chunk {n} at byte" in (tmp_path / "bad" / "table.md").read_text()
    capsys.readouterr()


def test_a_damaged_lock_start_is_never_nothing_was_locked(
    clean: Callable[[str], Path], tmp_path: Path
) -> None:
    src = clean("no-disturb-s-kcf.mcap")
    first = chunks(src)[0]  # the lock_start (frame 1) is in the first chunk
    bad = flipped(src, tmp_path / src.name, first.chunk_start_offset + first.chunk_length - 50)
    log = load_session(bad)
    assert not log.segments and log.damage
    assert not any("nothing was locked" in n for n in log.notes)
    assert any("could be read (the recording is damaged)" in n for n in log.notes)
