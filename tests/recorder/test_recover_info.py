"""rovlock recover and rovlock info, through the real CLI entry point."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from mcap.reader import SeekingReader

from lockctl.cli.main import main
from recorder import records as R
from recorder.read.reader import open_recording
from recorder.recover import recover
from recorder.writer import SessionWriter
from tests.support.writer_fixtures import (
    DT,
    T0,
    StepClock,
    frame_records,
    make_jpeg,
    sample_metadata,
    write_session,
)


def _cut(path: Path, fraction: float) -> Path:
    part = path.with_name(path.name + ".part")
    data = path.read_bytes()
    part.write_bytes(data[: int(len(data) * fraction)])
    return part


def test_recover_a_truncated_part_into_an_indexed_file(tmp_path: Path) -> None:
    path, submitted = write_session(tmp_path, frames=60, chunk_bytes=40_000)
    part = _cut(path, 0.6)
    path.rename(tmp_path / "original.mcap")
    source = part.read_bytes()
    report = recover(part)
    assert report.output == path and not report.complete and "incomplete" in report.stopped
    assert part.read_bytes() == source  # the source is only read
    with open(path, "rb") as f:  # indexed: the seeking reader finds a summary
        reader = SeekingReader(f)
        summary = reader.get_summary()
        assert summary is not None and summary.chunk_indexes
        n = sum(1 for _ in reader.iter_messages())
        assert n == report.messages == sum(summary.statistics.channel_message_counts.values())
        names = {m.name for m in reader.iter_metadata()}
        assert names == {"rovlock.session", "rovlock.recovery"}
        assert [a.name for a in reader.iter_attachments()] == ["config.toml"]
    with open_recording(path) as rec:
        frames = list(rec.records(["/camera/image/compressed"]))
    want = [r for r in submitted if isinstance(r, R.FrameRecord)]
    assert 10 < len(frames) < 60 and frames == want[: len(frames)]


def test_recover_skips_a_corrupt_chunk_and_goes_on(tmp_path: Path) -> None:
    path, _ = write_session(tmp_path, frames=60, chunk_bytes=40_000)
    data = bytearray(path.read_bytes())
    with open(path, "rb") as f:
        chunks = SeekingReader(f).get_summary().chunk_indexes
    bad = chunks[len(chunks) // 2]
    data[bad.chunk_start_offset + bad.chunk_length - 100] ^= 0xFF  # inside the records
    part = tmp_path / "damaged.mcap.part"
    part.write_bytes(bytes(data))
    report = recover(part)
    # the chunk's own length holds (the next record starts where it says): skip it, go on
    assert report.complete and report.stopped == "" and report.chunks == len(chunks)
    assert len(report.skipped) == 1
    assert f"chunk {len(chunks) // 2} at byte {bad.chunk_start_offset}" in report.skipped[0]
    assert "CRC mismatch" in report.skipped[0] and "skipped damaged chunk" in report.summary()
    with open_recording(path) as whole:
        lost = [
            m for m in whole.raw() if bad.message_start_time <= m.log_time <= bad.message_end_time
        ]
        total = sum(1 for _ in whole.raw())
    assert lost and report.messages == total - len(lost)
    with open_recording(report.output) as rec:
        assert rec.verify() == [] and sum(1 for _ in rec.raw()) == report.messages
        assert rec.all_metadata["rovlock.recovery"]["skipped"] == report.skipped


def test_recover_a_complete_file_copies_everything(tmp_path: Path) -> None:
    path, submitted = write_session(tmp_path, frames=10)
    report = recover(path, tmp_path / "copy.mcap")
    assert report.complete and report.stopped == ""
    with open_recording(report.output) as a, open_recording(path) as b:
        assert list(a.raw()) == list(b.raw())
        assert a.metadata == b.metadata


def test_recover_cli_never_overwrites(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path, _ = write_session(tmp_path, frames=20)
    part = _cut(path, 0.7)
    before = path.read_bytes()
    assert main(["recover", str(part)]) == 2
    err = capsys.readouterr().err
    assert "exists already" in err and err.count("\n") == 1
    assert path.read_bytes() == before
    out = tmp_path / "salvaged.mcap"
    assert main(["recover", str(part), "-o", str(out), "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["output"] == str(out) and report["messages"] > 0 and not report["complete"]
    assert main(["recover", str(part), "-o", str(out)]) == 2  # a second time: refused
    assert "exists already" in capsys.readouterr().err


@pytest.mark.parametrize("command", ["info", "recover"])
@pytest.mark.parametrize(
    ("content", "reason"),
    [
        (None, "does not exist"),
        (b"", "empty"),
        (b"PK\x03\x04 a zip", "not an MCAP file"),
        (b"\x89MCAP0\r\n\x01\x05", "no MCAP header"),
    ],
)
def test_bad_files_one_line_error(
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    command: str,
    content: bytes | None,
    reason: str,
) -> None:
    path = tmp_path / "bad.mcap.part"
    if content is not None:
        path.write_bytes(content)
    assert main([command, str(path)]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"rovlock {command}: error:") and err.count("\n") == 1
    if command == "info" and reason == "no MCAP header":
        reason = "not an MCAP file"
    assert reason in err
    assert sorted(p.name for p in tmp_path.iterdir()) == (
        [path.name] if content is not None else []
    )


def _session_with_events(folder: Path) -> Path:
    path = folder / "with-disturb-l-mosse-r2.mcap"
    meta = sample_metadata(path.name)
    meta["acquisition"] |= {"disturbance": "with", "object": "l", "tracker": "mosse", "repeat": 2}
    meta["tracker"]["name"] = "mosse"
    meta["vehicle"] = {"url": "sim", "params": {"FS_PILOT_TIMEOUT": 1.0, "JS_GAIN": 0.5}}
    clock = StepClock()
    with SessionWriter(path, metadata=meta, clock=clock, chunk_bytes=40_000) as w:
        roi = '{"roi": [10, 20, 30, 40], "tracker": "mosse", "params": {}, "seeds": {}}'
        w.submit(R.EventRecord(T0, "lock_start", 0, roi))
        for seq in range(90):
            clock.now += DT
            if seq in (30, 31, 32, 33, 70):
                continue  # frames the camera or the queue lost
            for r in frame_records(seq, T0 + seq * DT, make_jpeg(seq % 3)):
                if isinstance(r, R.TrackRecord) and seq % 2:
                    continue  # a slow tracker: every other frame
                w.submit(r)
            if seq == 50:
                w.submit(R.EventRecord(T0 + seq * DT, "track_lost", seq, '{"reason": "shrink"}'))
            if seq == 60:
                w.submit(R.EventRecord(T0 + seq * DT, "lock_start", seq, roi))
            if seq == 80:
                w.submit(R.EventRecord(T0 + seq * DT, "link_lost", seq, "{}"))
    return path


def test_info_json_has_everything(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = _session_with_events(tmp_path)
    assert main(["info", str(path), "--json"]) == 0
    s = json.loads(capsys.readouterr().out)
    assert s["acquisition"]["tracker"] == "mosse" and s["acquisition"]["repeat"] == 2
    assert s["vehicle"]["params"]["JS_GAIN"] == 0.5 and not s["truncated"]
    assert s["frames"]["recorded"] == 85 and s["frames"]["missing"] == 5
    assert s["frames"]["gaps"] == [{"after": 29, "missing": 4}, {"after": 69, "missing": 1}]
    assert s["frames"]["processed"] == len(
        [q for q in range(90) if q % 2 == 0 and q not in (30, 32, 70)]
    )
    cam = s["topics"]["/camera/image/compressed"]
    assert cam["count"] == 85  # 84 intervals over 89 frame periods (the gaps)
    assert cam["rate_hz"] == pytest.approx(84 / (89 * DT / 1e9), rel=1e-3)
    segs = s["segments"]
    assert [(g["start_frame"], g["ended_by"], g["roi"]) for g in segs] == [
        (0, "track_lost", [10, 20, 30, 40]),
        (60, "link_lost", [10, 20, 30, 40]),
    ]
    assert s["event_counts"] == {"lock_start": 2, "track_lost": 1, "link_lost": 1}
    assert s["drops"] == 0 and 2.9 < s["duration_s"] < 3.1


def test_info_text_on_a_truncated_file(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = _session_with_events(tmp_path)
    part = _cut(path, 0.5)
    assert main(["info", str(part)]) == 0
    out = capsys.readouterr().out
    assert "TRUNCATED" in out and f"rovlock recover {part}" in out
    assert "acquisition  with-disturb-l-mosse-r2.mcap: disturbance with, object l" in out
    assert "/camera/image/compressed" in out and "ended by end of file" in out
    assert main(["info", str(part), "--json"]) == 0
    s = json.loads(capsys.readouterr().out)
    assert s["truncated"] and 10 < s["frames"]["recorded"] < 85
