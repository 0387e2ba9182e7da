"""The CRCs MCAP offers, written and checked: the data section's and the summary's, and
the checksum of each metadata record, through the real commands (subprocesses).

Campaign 2026-12-23, N5: a bit flip inside the session metadata that leaves valid JSON
(gains x kp 4 -> 5) passed ``info``, ``export``, ``replay``, ``recover`` and ``check``; the
writer set the data-section CRC to 0, so no reader could catch it.  N18: one damaged
chunk had two time ranges (``info`` against ``export``/``check``).
"""

from __future__ import annotations

import json
import struct
import subprocess
import sys
import zlib
from collections.abc import Callable
from pathlib import Path

import pytest
from mcap.stream_reader import CRCValidationError, StreamReader

from tests.support.damage import chunks, flipped, summary

NAME = "no-disturb-s-kcf.mcap"


def rovlock(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "lockctl", *args], capture_output=True, text=True, timeout=120
    )


def kp_flipped(src: Path, dst: Path) -> Path:
    """A copy whose x-axis ``"kp": 4.0`` reads ``5.0``: one bit, still valid JSON."""
    data = bytearray(src.read_bytes())
    at = data.find(b'"kp": 4.0')
    assert at > 0
    data[at + 6] ^= 0x01  # "4" -> "5"
    dst.write_bytes(bytes(data))
    return dst


def data_end(path: Path) -> tuple[int, int]:
    """(offset of DataEnd, its data-section CRC)."""
    raw = path.read_bytes()
    (start,) = struct.unpack_from("<Q", raw, len(raw) - 28)
    op, length, crc = struct.unpack_from("<BQI", raw, start - 13)
    assert (op, length) == (0x0F, 4)
    return start - 13, crc


def test_the_writer_writes_the_data_summary_and_metadata_checks(
    clean: Callable[[str], Path],
) -> None:
    src = clean(NAME)
    raw = src.read_bytes()
    at, crc = data_end(src)
    assert crc != 0 and crc == zlib.crc32(raw[:at])
    (footer_crc,) = struct.unpack_from("<I", raw, len(raw) - 12)
    assert footer_crc != 0
    # mcap's own CRC-validating stream reader (data section and chunks) reads it through
    with open(src, "rb") as f:
        n = sum(1 for _ in StreamReader(f, validate_crcs=True).records)
    assert n > 0
    meta = next(m for m in summary(src).metadata_indexes if m.name == "rovlock.session")
    assert b"rovlock.crc32" in raw[meta.offset : meta.offset + meta.length]


def test_mcaps_own_reader_catches_the_metadata_bit_flip(
    clean: Callable[[str], Path], tmp_path: Path
) -> None:
    bad = kp_flipped(clean(NAME), tmp_path / NAME)
    with open(bad, "rb") as f, pytest.raises(CRCValidationError):
        for _ in StreamReader(f, validate_crcs=True).records:
            pass


@pytest.mark.parametrize(
    ("command", "status"),
    [
        (["info", "{f}"], 1),
        (["export", "{f}", "--to", "rosbag1", "-o", "{d}/x.bag"], 1),
        (["export", "{f}", "--to", "rosbag2", "-o", "{d}/x2"], 1),
        (["replay", "{f}", "--trackers", "kcf", "--jobs", "1", "--out", "{d}/res"], 1),
        (["recover", "{f}", "-o", "{d}/r.mcap"], 1),
        (["dataset", "check", "{d}/ds"], 1),
    ],
)
def test_a_metadata_bit_flip_that_leaves_valid_json_is_one_line_everywhere(
    clean: Callable[[str], Path], tmp_path: Path, command: list[str], status: int
) -> None:
    (tmp_path / "ds").mkdir()
    bad = kp_flipped(clean(NAME), tmp_path / "ds" / NAME)
    args = [a.format(f=bad, d=tmp_path) for a in command]
    res = rovlock(*args)
    text = res.stdout + res.stderr
    assert res.returncode == status, (res.returncode, text)
    assert "Traceback" not in text and "checksum mismatch" in text, text
    assert "rovlock.session" in text, text
    if command[0] in ("info", "export", "recover"):
        assert len(res.stderr.strip().splitlines()) == 1, res.stderr
    assert not (tmp_path / "x.bag").exists() and not (tmp_path / "r.mcap").exists()


def test_a_flip_no_other_check_covers_is_data_section_damage(
    clean: Callable[[str], Path], tmp_path: Path
) -> None:
    src = clean(NAME)
    ci = chunks(src)[1]  # its message index records follow the chunk: no CRC of their own
    bad = flipped(src, tmp_path / NAME, ci.chunk_start_offset + ci.chunk_length + 20, 0x01)
    res = rovlock("info", str(bad))
    assert res.returncode == 1 and "data section at byte" in res.stderr, res.stderr
    assert len(res.stderr.strip().splitlines()) == 1


def test_one_damaged_chunk_has_one_time_range_in_info_export_and_check(
    clean: Callable[[str], Path], tmp_path: Path
) -> None:
    src = clean(NAME)
    ci = chunks(src)[0]  # the first: the first readable message is then later
    (tmp_path / "ds").mkdir()
    bad = flipped(src, tmp_path / "ds" / NAME, ci.chunk_start_offset + ci.chunk_length - 100)
    info = rovlock("info", str(bad), "--json")
    ranges = {
        d["text"].split("(log time ")[1].split(")")[0] for d in json.loads(info.stdout)["damaged"]
    }
    assert len(ranges) == 1, ranges
    (only,) = ranges
    assert only.startswith("0.000..") and "-" not in only, only
    export = rovlock("export", str(bad), "--to", "rosbag1", "-o", str(tmp_path / "x.bag"))
    check = rovlock("dataset", "check", str(tmp_path / "ds"))
    assert export.returncode == 1 and f"(log time {only})" in export.stderr, export.stderr
    assert check.returncode == 1 and f"(log time {only})" in check.stdout, check.stdout
