"""recorder.read.reader: a recording read back into the records that were written."""

from __future__ import annotations

import math
import shutil
from collections import defaultdict
from pathlib import Path

import pytest

from recorder import records as R
from recorder.errors import RecorderError
from recorder.read.reader import jpeg_size, open_recording
from tests.support.writer_fixtures import make_jpeg, sample_metadata, write_session


def by_type(records: list) -> dict[str, list]:
    out: dict[str, list] = defaultdict(list)
    for r in records:
        out[type(r).__name__].append(r)
    return out


def assert_same_records(got: list, want: list) -> None:
    g, w = by_type(got), by_type(want)
    assert set(g) == set(w)
    for name in w:
        assert len(g[name]) == len(w[name]), name
        for a, b in zip(g[name], w[name], strict=True):
            if name == "ImuRecord":  # angles come back from a quaternion; time_boot_ms is lost
                assert a.stamp_ns == b.stamp_ns
                assert a.yawspeed == b.yawspeed and a.rollspeed == b.rollspeed
                for x, y in zip(a[1:4], b[1:4], strict=True):
                    assert math.isclose(x, y, abs_tol=1e-12)
            else:
                assert a == b, name


def test_finished_recording_reads_back_every_record(tmp_path: Path) -> None:
    path, submitted = write_session(tmp_path)
    with open_recording(path) as rec:
        assert not rec.truncated
        assert rec.metadata == sample_metadata()
        assert rec.topics["/camera/image/compressed"] == ("sensor_msgs/msg/CompressedImage", 40)
        assert rec.topics["/lock/annotations"] == ("foxglove_msgs/msg/ImageAnnotations", 40)
        assert [a.name for a in rec.attachments()] == ["config.toml"]
        assert rec.attachments()[0].data == b"[lock]\ntracker = 'csrt'\n"
        got = list(rec.records())
        log_times = [m.log_time for m in rec.raw()]
        assert log_times == sorted(log_times)
        assert rec.start_ns == log_times[0] and rec.end_ns == log_times[-1]
    assert_same_records(got, submitted)
    frames = [r for r in got if isinstance(r, R.FrameRecord)]
    assert [f.seq for f in frames] == list(range(40))
    assert (frames[0].width, frames[0].height) == (320, 240)


def test_topic_filter_and_raw_messages(tmp_path: Path) -> None:
    path, submitted = write_session(tmp_path, frames=10)
    with open_recording(path) as rec:
        tracks = list(rec.records(["/lock/track"]))
        assert tracks == [r for r in submitted if isinstance(r, R.TrackRecord)]
        raw = list(rec.messages(["/lock/annotations"]))
        assert len(raw) == 10
        topic, typename, _, data = raw[0]
        ann = rec.deserialize(data, typename)
        assert [p.outline_color.r for p in ann.points] == [1.0, 0.0]  # reference red
        assert [p.outline_color.b for p in ann.points] == [0.0, 1.0]  # tracked blue


def test_truncated_file_reads_what_is_there(tmp_path: Path) -> None:
    path, submitted = write_session(tmp_path, frames=60, chunk_bytes=32 * 1024)
    part = tmp_path / "cut.mcap.part"
    data = path.read_bytes()
    part.write_bytes(data[: len(data) * 2 // 3])
    with open_recording(part) as rec:
        assert rec.truncated
        assert rec.stopped
        assert rec.metadata == sample_metadata()
        frames = [r for r in rec.records(["/camera/image/compressed"])]
        n = rec.topics["/camera/image/compressed"][1]
    assert 10 < n < 60 and len(frames) == n
    want = [r for r in submitted if isinstance(r, R.FrameRecord)][:n]
    assert frames == want


def test_a_finished_part_is_flagged_truncated_but_read_whole(tmp_path: Path) -> None:
    path, submitted = write_session(tmp_path, frames=5)
    part = tmp_path / "x.mcap.part"
    shutil.copy(path, part)
    with open_recording(part) as rec:
        assert rec.truncated and not rec.stopped
        assert len(list(rec.records())) == len(submitted)


@pytest.mark.parametrize(
    ("content", "reason"),
    [
        (None, "does not exist"),
        (b"", "is empty"),
        (b"hello world, not an mcap file", "not an MCAP file"),
        (b"\x89MCAP0\r\n" + b"\xff" * 40, "not an MCAP file"),
    ],
)
def test_bad_files_give_one_line_errors(tmp_path: Path, content: bytes | None, reason: str) -> None:
    path = tmp_path / "bad.mcap"
    if content is not None:
        path.write_bytes(content)
    with pytest.raises(RecorderError, match=reason) as info:
        open_recording(path)
    assert "\n" not in str(info.value)


def test_a_plain_mcap_is_not_a_rovlock_recording(tmp_path: Path) -> None:
    from mcap.writer import Writer

    path = tmp_path / "other.mcap"
    with open(path, "wb") as f:
        w = Writer(f)
        w.start(profile="ros2", library="test")
        w.finish()
    with pytest.raises(RecorderError, match="not a rovlock recording"):
        open_recording(path)
    with open_recording(path, strict=False) as rec:
        assert rec.topics == {} and rec.metadata == {}


def test_jpeg_size_reads_the_sof_marker() -> None:
    for w, h in [(320, 240), (1920, 1080), (641, 481)]:
        assert jpeg_size(make_jpeg(3, w, h)) == (w, h)
    assert jpeg_size(b"not a jpeg") == (0, 0)
