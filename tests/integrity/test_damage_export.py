"""``rovlock export`` refuses a damaged recording (exit 1, nothing left behind) unless
``--salvage``, which exports what is intact and names what it left out."""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path

import pytest
import yaml
from rosbags.highlevel import AnyReader

from lockctl.cli.main import main
from recorder.read.reader import open_recording
from tests.support.damage import chunk_keys, chunks, flipped, mid_chunk, spots


@pytest.fixture
def broken(clean: Callable[[str], Path], tmp_path: Path) -> Path:
    src = clean("no-disturb-s-kcf.mcap")
    return flipped(src, tmp_path / src.name, spots(src)["header_compression_length"])


@pytest.mark.parametrize("target", ["rosbag1", "rosbag2", "rosbag2-sqlite3"])
def test_export_refuses_a_damaged_recording_and_leaves_nothing(
    broken: Path, target: str, capsys: pytest.CaptureFixture[str]
) -> None:
    code = main(["export", str(broken), "--to", target])
    out, err = capsys.readouterr()
    assert code == 1 and out == "" and len(err.strip().splitlines()) == 1
    assert f"is damaged: chunk {mid_chunk(broken)} at byte" in err and "--salvage" in err
    assert [p.name for p in broken.parent.iterdir()] == [broken.name]


def test_export_of_a_folder_refuses_before_writing_any(
    broken: Path, clean: Callable[[str], Path], capsys: pytest.CaptureFixture[str]
) -> None:
    good = broken.with_name("bubble-disturb-s-kcf.mcap")
    good.write_bytes(clean("no-disturb-s-kcf.mcap").read_bytes())
    assert main(["export", str(broken.parent), "--to", "rosbag2"]) == 1
    assert sorted(p.name for p in broken.parent.iterdir()) == sorted([broken.name, good.name])
    capsys.readouterr()


@pytest.mark.parametrize("target", ["rosbag1", "rosbag2"])
def test_salvage_exports_what_is_intact_and_says_what_was_skipped(
    broken: Path,
    clean: Callable[[str], Path],
    target: str,
    capsys: pytest.CaptureFixture[str],
) -> None:
    src = clean("no-disturb-s-kcf.mcap")
    n = mid_chunk(src)
    lost = chunk_keys(src, chunks(src)[n])
    with open_recording(src) as rec:
        want = [
            (m.topic, m.log_time, m.data)
            for m in rec.raw()
            if (m.log_time, m.sequence, m.data) not in lost
        ]
    out = broken.with_name("out.bag" if target == "rosbag1" else "out.ros2")
    assert main(["export", str(broken), "--to", target, "-o", str(out), "--salvage"]) == 0
    printed = capsys.readouterr().out
    assert f"{len(want)} messages" in printed and f"skipped damaged chunk {n} at byte" in printed
    with AnyReader([out]) as reader:  # rosbags reads the salvaged bag whole
        got = [
            (c.topic, t, bytes(d)) for c, t, d in reader.messages() if c.topic != "/rovlock/session"
        ]
    assert len(got) == len(want)
    if target == "rosbag2":  # CDR copied as it was, and metadata.yaml says what is missing
        assert sorted(got) == sorted(want)
        info = yaml.safe_load((out / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
        assert f"chunk {n} " in json.loads(info["custom_data"]["rovlock.skipped"])[0]
