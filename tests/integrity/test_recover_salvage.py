"""``rovlock recover`` salvages the intact chunks after a damaged first chunk, attachment
or metadata length, and the writer's error says what recover then gets.

Campaign 2026-12-23, N3: with the first chunk (where the channels were defined), the
attachment or the metadata length damaged, recover said "salvaged 0 messages", exit 0,
and wrote an empty file although every later chunk was intact.  N15: a writer error said
"914 records kept" where recover got 678 messages.
"""

from __future__ import annotations

import json
import re
import resource
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path

import pytest

from tests.support.damage import chunk_keys, chunks, summary

NAME = "no-disturb-s-kcf.mcap"


def rovlock(*args: str, **kw: object) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "lockctl", *args],
        capture_output=True,
        text=True,
        timeout=120,
        **kw,  # type: ignore[arg-type]
    )


def salvaged(res: subprocess.CompletedProcess[str]) -> int:
    assert res.returncode == 0, res.stderr
    m = re.search(r"salvaged (\d+) messages", res.stdout + res.stderr)
    assert m, res.stdout + res.stderr
    return int(m.group(1))


def part_of(src: Path, dst: Path, damage: Callable[[bytearray], None]) -> Path:
    """The first two thirds of ``src`` (a crash's .part), with ``damage`` done to it."""
    data = bytearray(src.read_bytes()[: src.stat().st_size * 2 // 3])
    damage(data)
    dst.write_bytes(bytes(data))
    return dst


def _offsets(src: Path) -> dict[str, int]:
    s = summary(src)
    meta = next(m for m in s.metadata_indexes if m.name == "rovlock.session")
    att = s.attachment_indexes[0]
    c0 = chunks(src)[0]
    return {
        "chunk0_records": c0.chunk_start_offset + c0.chunk_length // 2,
        "chunk0_crc": c0.chunk_start_offset + 33,
        "attachment_length": att.offset + 2,  # +256 bytes: it no longer ends at a record
        "attachment_opcode": att.offset,
        "metadata_length": meta.offset + 2,
        "metadata_length_small": meta.offset + 1,
    }


@pytest.mark.parametrize(
    "where",
    [
        "chunk0_records",
        "chunk0_crc",
        "attachment_length",
        "attachment_opcode",
        "metadata_length",
        "metadata_length_small",
    ],
)
def test_recover_of_a_part_with_early_damage_salvages_the_later_chunks(
    clean: Callable[[str], Path], tmp_path: Path, where: str
) -> None:
    src = clean(NAME)
    at = _offsets(src)[where]
    (tmp_path / "ok").mkdir()
    (tmp_path / "bad").mkdir()
    good = part_of(src, tmp_path / "ok" / f"{NAME}.part", lambda d: None)
    reference = salvaged(rovlock("recover", str(good)))

    def hit(d: bytearray) -> None:
        d[at] ^= 0x01 if where.endswith("_small") else 0xFF if "opcode" in where else 0x01

    bad = part_of(src, tmp_path / "bad" / f"{NAME}.part", hit)
    res = rovlock("recover", str(bad))
    got = salvaged(res)
    lost = len(chunk_keys(src, chunks(src)[0])) if where.startswith("chunk0") else 0
    assert got == reference - lost and got > 0, (got, reference, lost, res.stdout)
    assert "skipped damaged" in res.stdout + res.stderr
    info = rovlock("info", str(tmp_path / "bad" / NAME), "--json")
    assert info.returncode == 0, info.stderr
    assert json.loads(info.stdout)["messages"] == got


def test_the_writer_errors_count_of_kept_messages_is_what_recover_gets(tmp_path: Path) -> None:
    def limit() -> None:
        resource.setrlimit(resource.RLIMIT_FSIZE, (600 * 1024, 600 * 1024))

    out = tmp_path / "rec"
    res = rovlock(
        *("lock", "--vehicle", "sim", "--tracker", "mosse", "--roi", "auto"),
        *("--duration", "4", "--out", str(out), "--json"),
        preexec_fn=limit,
    )
    text = res.stdout + res.stderr
    kept_re = r"(\d+) messages kept, salvage them with: rovlock recover (\S+?\.mcap\.part)"
    m = re.search(kept_re, text)
    assert m, text[-3000:]
    kept, part = int(m.group(1)), Path(m.group(2))
    assert part.name.endswith(".mcap.part") and part.exists()
    assert salvaged(rovlock("recover", str(part))) == kept
