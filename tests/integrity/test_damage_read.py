"""A damaged recording is noticed wherever it is read: ``rovlock info`` and the library.

Each damaged file is a real recording (the real writer, a real tracker) with one byte
flipped at a place a disk or a copy can hit: a chunk's records, each field of a chunk
header, the summary, the session metadata, the attachment (``damage.spots``).  The mcap
library's own CRC-validating readers and rosbags read the same files: whatever they find
damaged, rovlock finds damaged too, and none of them flags the clean file.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import pytest
from mcap.reader import NonSeekingReader
from rosbags.highlevel import AnyReader

from lockctl.cli.main import main
from recorder.errors import DamagedError
from recorder.read.reader import open_recording
from tests.support.damage import chunk_keys, chunks, flipped, mid_chunk, spots

SPOTS = (
    "records",
    "header_length",
    "header_start_time",
    "header_end_time",
    "header_uncompressed_size",
    "header_crc",
    "header_compression_length",
    "header_records_length",
    "summary",
    "session_metadata",
    "attachment",
)


@pytest.fixture(scope="module")
def damaged(clean: Callable[[str], Path], tmp_path_factory: pytest.TempPathFactory) -> dict:
    src = clean("no-disturb-s-kcf.mcap")
    folder = tmp_path_factory.mktemp("damaged")
    return {name: flipped(src, folder / f"{name}.mcap", off) for name, off in spots(src).items()}


def _info(path: Path, capsys: pytest.CaptureFixture[str], *extra: str) -> tuple[int, str, str]:
    code = main(["info", str(path), *extra])
    out, err = capsys.readouterr()
    return code, out, err


@pytest.mark.parametrize("spot", SPOTS)
def test_info_names_the_damage_in_one_line_and_exits_1(
    damaged: dict, spot: str, capsys: pytest.CaptureFixture[str]
) -> None:
    code, out, err = _info(damaged[spot], capsys)
    assert code == 1, (spot, err)
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "is damaged:" in lines[0] and "internal error" not in err
    if spot.startswith(("records", "header")):
        assert f"chunk {mid_chunk(damaged[spot])} at byte" in lines[0] and "log time" in lines[0]
        assert "DAMAGED" in out  # the summary is printed, with the damaged parts listed


def test_info_of_the_clean_file_is_0(
    clean: Callable[[str], Path], capsys: pytest.CaptureFixture[str]
) -> None:
    code, out, err = _info(clean("no-disturb-s-kcf.mcap"), capsys)
    assert code == 0 and err == "" and "DAMAGED" not in out


def test_info_json_lists_the_damaged_chunk_with_its_time_range(
    damaged: dict, clean: Callable[[str], Path], capsys: pytest.CaptureFixture[str]
) -> None:
    import json

    code, out, _ = _info(damaged["records"], capsys, "--json")
    data = json.loads(out)
    src = clean("no-disturb-s-kcf.mcap")
    mid = chunks(src)[mid_chunk(src)]
    assert code == 1 and len(data["damaged"]) == 1
    d = data["damaged"][0]
    assert d["what"] == "chunk" and d["offset"] == mid.chunk_start_offset
    assert (d["start_ns"], d["end_ns"]) == (mid.message_start_time, mid.message_end_time)
    assert 0 < d["start_s"] < d["end_s"] and "CRC mismatch" in d["reason"]


@pytest.mark.parametrize("spot", [s for s in SPOTS if s.startswith(("records", "header"))])
def test_library_raises_or_skips_a_damaged_chunk(
    damaged: dict, clean: Callable[[str], Path], spot: str
) -> None:
    with open_recording(clean("no-disturb-s-kcf.mcap")) as rec:
        whole = list(rec.raw())
    n = mid_chunk(clean("no-disturb-s-kcf.mcap"))
    mid = chunks(clean("no-disturb-s-kcf.mcap"))[n]
    with open_recording(damaged[spot]) as rec:
        with pytest.raises(DamagedError, match=f"chunk {n} at byte"):
            list(rec.raw())
        got = list(rec.raw(skip_damaged=True))
        assert [d.what for d in rec.verify()] == ["chunk"]
    lost = chunk_keys(clean("no-disturb-s-kcf.mcap"), mid)
    assert lost and got == [m for m in whole if (m.log_time, m.sequence, m.data) not in lost]


def test_damaged_summary_is_read_as_a_stream_with_every_message(
    damaged: dict, clean: Callable[[str], Path]
) -> None:
    with open_recording(clean("no-disturb-s-kcf.mcap")) as rec:
        whole = list(rec.raw())
    with open_recording(damaged["summary"]) as rec:
        assert [d.what for d in rec.damage] == ["summary"] and not rec.truncated
        assert list(rec.raw(skip_damaged=True)) == whole


def test_damaged_session_metadata_refuses_to_open_in_one_line(damaged: dict) -> None:
    with pytest.raises(DamagedError, match="metadata rovlock.session at byte"):
        open_recording(damaged["session_metadata"])


def _mcap_rejects(path: Path) -> bool:
    try:
        with open(path, "rb") as f:
            for _ in NonSeekingReader(f, validate_crcs=True).iter_messages():
                pass
    except Exception:  # noqa: BLE001 - any failure of the third-party reader counts
        return True
    return False


def _rosbags_rejects(path: Path) -> bool:
    try:
        with AnyReader([path]) as reader:
            for _ in reader.messages():
                pass
    except Exception:  # noqa: BLE001 - any failure of the third-party reader counts
        return True
    return False


def _rovlock_rejects(path: Path) -> bool:
    try:
        with open_recording(path) as rec:
            return bool(rec.verify())
    except DamagedError:
        return True


def test_third_party_readers_agree_on_what_is_damaged(
    damaged: dict, clean: Callable[[str], Path]
) -> None:
    good = clean("no-disturb-s-kcf.mcap")
    assert not (_mcap_rejects(good) or _rosbags_rejects(good) or _rovlock_rejects(good))
    ours = {s for s, p in damaged.items() if _rovlock_rejects(p)}
    mcap = {s for s, p in damaged.items() if _mcap_rejects(p)}
    rosbags = {s for s, p in damaged.items() if _rosbags_rejects(p)}
    assert ours == set(SPOTS)  # rovlock finds every one
    # the CRC of a chunk's records: all three readers find it
    assert {"records", "header_crc"} <= mcap & rosbags
    # what a third-party reader finds, rovlock finds too (they miss header fields that
    # only a comparison with the chunk index shows, and metadata/attachment damage)
    assert mcap <= ours and rosbags <= ours
