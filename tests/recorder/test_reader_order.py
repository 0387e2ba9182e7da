"""recorder.read.reader: a finished file is read in file order, and that is log-time order.

The writer stamps log times non-decreasing under its submit lock and writes them in that
order from one thread, so its chunks only touch in log time; the reader then reads chunk
by chunk in file order instead of mcap's merge of the chunk indexes.  These tests prove
the order on files of many chunks with interleaved topics (also with a clock that steps
back, and ties), and that files of other writers (overlapping chunks, unsorted chunks,
compressed chunks) still come out in log-time order.
"""

from __future__ import annotations

from pathlib import Path

import pytest
from mcap.reader import SeekingReader, make_reader
from mcap.writer import CompressionType, Writer

from recorder.read.reader import open_recording
from recorder.writer import SessionWriter
from tests.support.writer_fixtures import frame_records, make_jpeg, sample_metadata, session_extras

T0 = 1_700_000_000_000_000_000


class JumpyClock:
    """An injected wall clock that repeats values and steps back (an NTP step)."""

    def __init__(self) -> None:
        self.calls = 0

    def __call__(self) -> int:
        self.calls += 1
        step_back = 5_000_000 if self.calls % 37 == 0 else 0
        return T0 + (self.calls // 3) * 1000 - step_back  # three calls share each value


def _write(folder: Path, frames: int = 60) -> Path:
    path = folder / "no-disturb-s-csrt.mcap"
    with SessionWriter(
        path, metadata=sample_metadata(), chunk_bytes=8 * 1024, clock=JumpyClock()
    ) as writer:
        for r in session_extras(T0):
            writer.submit(r)
        for seq in range(frames):
            for r in frame_records(seq, T0 + seq * 33_333_333, make_jpeg(seq)):
                assert writer.submit(r)
    return path


def _mcap_merge(path: Path, topics: list[str] | None = None) -> list[tuple]:
    """What the reader gave before: mcap's log-time merge of the chunk indexes."""
    with open(path, "rb") as fh:
        it = SeekingReader(fh).iter_messages(topics=topics, log_time_order=True)
        return [(c.topic, m.log_time, m.sequence, m.data) for _s, c, m in it]


def _file_order(path: Path) -> list[tuple]:
    with open(path, "rb") as fh:
        it = make_reader(fh).iter_messages(log_time_order=False)
        return [(c.topic, m.log_time, m.sequence, m.data) for _s, c, m in it]


def _raw(path: Path, topics: list[str] | None = None, *, strict: bool = True) -> list[tuple]:
    with open_recording(path, strict=strict) as rec:
        assert not rec.truncated
        return [(m.topic, m.log_time, m.sequence, m.data) for m in rec.raw(topics)]


def test_writer_files_are_in_log_time_order_in_file_order(tmp_path: Path) -> None:
    path = _write(tmp_path)
    with open(path, "rb") as fh:
        summary = SeekingReader(fh).get_summary()
    chunks = sorted(summary.chunk_indexes, key=lambda c: c.chunk_start_offset)
    assert len(chunks) >= 8
    # the writer's claim: no chunk starts before the previous one ends ...
    for a, b in zip(chunks, chunks[1:], strict=False):
        assert a.message_end_time <= b.message_start_time
    # ... and the messages are non-decreasing in file order, although the clock stepped
    # back: the writer holds the log time at the last one given
    ordered = _file_order(path)
    times = [t for _, t, _, _ in ordered]
    assert times == sorted(times)
    assert len(set(times)) < len(times)  # ties exist, so their order is tested too
    # interleaved topics: chunks hold several topics each
    assert sum(len(c.message_index_offsets) > 3 for c in chunks) >= len(chunks) - 1


def test_raw_is_log_time_order_the_same_as_mcaps_merge(tmp_path: Path) -> None:
    path = _write(tmp_path)
    merged = _mcap_merge(path)
    got = _raw(path)
    assert got == merged  # same messages, same order, ties included
    assert [t for _, t, _, _ in got] == sorted(t for _, t, _, _ in got)
    assert len({topic for topic, *_ in got}) >= 8
    topics = ["/lock/track", "/camera/image/compressed", "/vehicle/imu"]
    assert _raw(path, topics) == _mcap_merge(path, topics)
    assert _raw(path, topics) == [m for m in merged if m[0] in topics]


def test_records_keep_the_order_and_frame_seq(tmp_path: Path) -> None:
    path = _write(tmp_path, frames=30)
    with open_recording(path) as rec:
        frames = [r.seq for r in rec.records(["/camera/image/compressed"])]
        tracks = [r.frame_seq for r in rec.records(["/lock/track"])]
    assert frames == list(range(30)) and tracks == list(range(30))


def _foreign(path: Path, batches: list[list[int]], compression: CompressionType) -> None:
    """A ros2 MCAP of another writer: one chunk per batch of log times, as given."""
    with open(path, "wb") as fh:
        w = Writer(fh, chunk_size=1 << 30, compression=compression)
        w.start(profile="ros2", library="another writer")
        sid = w.register_schema("std_msgs/msg/String", "ros2msg", b"string data")
        cids = [w.register_channel(f"/t{i}", "cdr", sid) for i in range(3)]
        n = 0
        for batch in batches:
            for t in batch:
                w.add_message(cids[n % 3], t, n.to_bytes(4, "little"), t, n)
                n += 1
            w.flush()  # closes the chunk: one chunk per batch
        w.finish()


@pytest.mark.parametrize(
    "batches",
    [
        [[10, 20, 30], [25, 26, 40], [5, 50]],  # chunks overlap: mcap's merge
        [[30, 10, 20], [40, 35, 35, 31], [50]],  # chunks apart, unsorted inside
        [[10, 20, 20], [20, 20, 30], [30, 31]],  # chunks touch, ties across them
    ],
)
@pytest.mark.parametrize(
    "compression", [CompressionType.NONE, CompressionType.ZSTD, CompressionType.LZ4]
)
def test_other_writers_files_come_out_in_log_time_order(
    tmp_path: Path, batches: list[list[int]], compression: CompressionType
) -> None:
    path = tmp_path / "other.mcap"
    _foreign(path, batches, compression)
    with open(path, "rb") as fh:
        assert len(SeekingReader(fh).get_summary().chunk_indexes) == len(batches)
    got = _raw(path, strict=False)
    assert got == _mcap_merge(path)
    assert [t for _, t, _, _ in got] == sorted(t for batch in batches for t in batch)
    assert _raw(path, ["/t1"], strict=False) == _mcap_merge(path, ["/t1"])
