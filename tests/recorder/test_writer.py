"""SessionWriter: the file others read (rosbags, mcap), the queue, chunks, naming, bad input."""

from __future__ import annotations

import json
import os
import threading
import time
from pathlib import Path

import pytest
from mcap.reader import SeekingReader
from rosbags.highlevel import AnyReader

from recorder import records as R
from recorder.errors import RecorderError
from recorder.naming import next_free_path
from recorder.read.reader import open_recording
from recorder.recover import Scan
from recorder.typestore import TOPIC_TYPES, validate_metadata
from recorder.writer import SessionWriter
from tests.support.writer_fixtures import (
    DT,
    T0,
    StepClock,
    frame_records,
    make_jpeg,
    sample_metadata,
    session_extras,
    write_session,
)


def test_rosbags_anyreader_reads_every_topic_with_the_embedded_types(tmp_path: Path) -> None:
    path, submitted = write_session(tmp_path, frames=30)
    seen: dict[str, int] = {}
    with AnyReader([path]) as reader:  # no default typestore: types come from the file
        assert {c.msgtype for c in reader.connections} <= set(TOPIC_TYPES.values())
        for conn, _t, raw in reader.messages(connections=reader.connections):
            msg = reader.deserialize(raw, conn.msgtype)
            seen[conn.topic] = seen.get(conn.topic, 0) + 1
            if conn.topic == "/lock/track":
                assert msg.tracker == "csrt" and msg.frame_seq == seen[conn.topic] - 1
            if conn.topic == "/lock/annotations":
                ref, cur = msg.points
                assert (ref.outline_color.r, ref.outline_color.b) == (1.0, 0.0)  # red
                assert (cur.outline_color.r, cur.outline_color.b) == (0.0, 1.0)  # blue
                assert len(ref.points) == 4 and ref.type == 2  # LINE_LOOP
    expected = set(TOPIC_TYPES) - {"/camera/video"}
    assert set(seen) == expected
    assert seen["/camera/image/compressed"] == 30 and seen["/lock/event"] == 1


def test_mcap_seeking_reader_profile_encodings_qos_and_schema_names(tmp_path: Path) -> None:
    path, _ = write_session(tmp_path, frames=5)
    with open(path, "rb") as f:
        reader = SeekingReader(f)
        assert reader.get_header().profile == "ros2"
        summary = reader.get_summary()
        assert summary is not None
        names = {s.name for s in summary.schemas.values()}
        assert "foxglove_msgs/msg/ImageAnnotations" in names
        assert all(s.encoding == "ros2msg" for s in summary.schemas.values())
        for ch in summary.channels.values():
            assert ch.message_encoding == "cdr"
            assert "reliability: 1" in ch.metadata["offered_qos_profiles"]
            assert summary.schemas[ch.schema_id].name == TOPIC_TYPES[ch.topic]
        n = sum(1 for _ in reader.iter_messages(log_time_order=True))
        assert n == sum(summary.statistics.channel_message_counts.values())
        meta = {m.name: m.metadata for m in reader.iter_metadata()}
        session = {k: json.loads(v) for k, v in meta["rovlock.session"].items()}
        validate_metadata(session)
        assert json.loads(meta["rovlock.stats"]["frames"]) == 5
        (att,) = list(reader.iter_attachments())
        assert att.name == "config.toml" and att.data.startswith(b"[lock]")


def test_h264_frames_go_to_camera_video_with_the_exact_foxglove_name(tmp_path: Path) -> None:
    path = tmp_path / "bubble-disturb-l-kcf.mcap"
    annexb = b"\x00\x00\x00\x01\x67\x42\x00\x1f" + bytes(range(40))
    meta = sample_metadata(path.name) | {"video": {"format": "h264", "width": 64, "height": 48}}
    meta["acquisition"] |= {"disturbance": "bubble", "object": "l", "tracker": "kcf"}
    meta["tracker"]["name"] = "kcf"
    with SessionWriter(path, metadata=meta, clock=StepClock()) as w:
        for seq in range(3):
            w.submit(R.FrameRecord(seq, T0 + seq * DT, "h264", annexb, 64, 48))
    with AnyReader([path]) as reader:
        (conn,) = reader.connections
        assert (conn.topic, conn.msgtype) == ("/camera/video", "foxglove_msgs/msg/CompressedVideo")
        msgs = [reader.deserialize(raw, conn.msgtype) for _, _, raw in reader.messages()]
        assert [m.format for m in msgs] == ["h264"] * 3
        assert msgs[1].data.tobytes() == annexb and msgs[1].timestamp.nanosec == (T0 + DT) % 10**9
    with open_recording(path) as rec:
        frames = list(rec.records())
    assert frames == [R.FrameRecord(s, T0 + s * DT, "h264", annexb, 64, 48) for s in range(3)]


class GatedConverter:
    """Wraps the real converter; the writer thread waits at ``gate`` before each record."""

    def __init__(self) -> None:
        from recorder.convert import Converter

        self.inner = Converter()
        self.gate = threading.Event()

    def messages(self, record: object) -> list:
        assert self.gate.wait(30)
        return self.inner.messages(record)

    def schema_text(self, typename: str) -> str:
        return self.inner.schema_text(typename)

    def qos(self, topic: str) -> str:
        return self.inner.qos(topic)


def test_overload_never_blocks_counts_drops_and_records_a_drop_event(tmp_path: Path) -> None:
    conv = GatedConverter()
    w = SessionWriter(
        tmp_path / "no-disturb-s-csrt.mcap",
        metadata=sample_metadata(),
        queue_size=8,
        converter=conv,
        clock=StepClock(),
    ).open()
    jpeg = make_jpeg(0)
    results = []
    started = time.perf_counter()
    for seq in range(20):  # the writer thread is stuck: only the queue takes records
        results.append(w.submit(R.FrameRecord(seq, T0 + seq * DT, "jpeg", jpeg, 320, 240)))
    elapsed = time.perf_counter() - started
    assert elapsed < 0.5  # 20 submits against a stuck writer return at once
    accepted = sum(results)
    assert 8 <= accepted <= 9  # the queue, plus the one the thread holds at the gate
    assert w.stats.drops == 20 - accepted
    conv.gate.set()
    path = w.finish()
    with open_recording(path) as rec:
        events = [r for r in rec.records(["/lock/event"]) if r.kind == "drop"]
        frames = [r.seq for r in rec.records(["/camera/image/compressed"])]
        stats = rec.all_metadata["rovlock.stats"]
    assert sum(json.loads(e.detail)["dropped"] for e in events) == 20 - accepted
    assert json.loads(events[-1].detail)["by_type"] == {"FrameRecord": 20 - accepted}
    assert frames == [s for s, ok in enumerate(results) if ok]
    assert stats["drops"] == 20 - accepted


def _messages_on_disk(part: Path) -> int:
    with open(part, "rb") as f:
        from mcap.records import Message

        return sum(isinstance(r, Message) for r in Scan(f, part.stat().st_size))


def test_chunks_close_by_time_while_recording(tmp_path: Path) -> None:
    w = SessionWriter(
        tmp_path / "no-disturb-s-csrt.mcap", metadata=sample_metadata(), chunk_seconds=0.2
    ).open()
    try:
        records = frame_records(0, T0, make_jpeg(0))
        for r in records:
            assert w.submit(r)
        submitted = time.monotonic()
        deadline = submitted + 5.0
        while _messages_on_disk(w.part_path) < 8 and time.monotonic() < deadline:
            time.sleep(0.02)
        on_disk = time.monotonic() - submitted
        assert _messages_on_disk(w.part_path) == 8  # 7 records, the deviation gives two
        assert on_disk < 2.0  # closed by time (0.2 s) long before a 4 MB chunk fills
    finally:
        w.finish()


def test_chunks_close_by_size(tmp_path: Path) -> None:
    path, _ = write_session(tmp_path, frames=40, chunk_bytes=100_000)
    with open(path, "rb") as f:
        summary = SeekingReader(f).get_summary()
    assert summary is not None
    total = sum(c.chunk_length for c in summary.chunk_indexes)
    assert len(summary.chunk_indexes) >= total // 200_000  # none grew far past the size
    assert max(c.uncompressed_size for c in summary.chunk_indexes) < 100_000 + 60_000


def test_never_overwrites_and_the_next_repeat_gets_rN(tmp_path: Path) -> None:
    path, _ = write_session(tmp_path, frames=1)
    before = path.read_bytes()
    with pytest.raises(RecorderError, match="exists already"):
        SessionWriter(path, metadata=sample_metadata()).open()
    assert path.read_bytes() == before
    nxt = next_free_path(tmp_path, "no", "s", "csrt")
    assert nxt.name == "no-disturb-s-csrt-r2.mcap"
    (tmp_path / "no-disturb-s-csrt-r2.mcap.part").write_bytes(b"a crashed one")
    assert next_free_path(tmp_path, "no", "s", "csrt").name == "no-disturb-s-csrt-r3.mcap"
    with pytest.raises(RecorderError, match="rovlock recover"):
        r2 = tmp_path / "no-disturb-s-csrt-r2.mcap"
        SessionWriter(r2, metadata=sample_metadata(r2.name)).open()
    assert (tmp_path / "no-disturb-s-csrt-r2.mcap.part").read_bytes() == b"a crashed one"


def test_publish_refuses_a_file_that_appeared_meanwhile(tmp_path: Path) -> None:
    w = SessionWriter(tmp_path / "no-disturb-s-csrt.mcap", metadata=sample_metadata()).open()
    w.submit(R.EventRecord(T0, "mark", -1, "{}"))
    (tmp_path / "no-disturb-s-csrt.mcap").write_bytes(b"someone else's")
    with pytest.raises(RecorderError, match="kept as"):
        w.finish()
    assert (tmp_path / "no-disturb-s-csrt.mcap").read_bytes() == b"someone else's"
    with open_recording(w.part_path) as rec:
        assert rec.topics["/lock/event"][1] == 1


def test_bad_input(tmp_path: Path) -> None:
    meta = sample_metadata()
    with pytest.raises(RecorderError, match="does not exist"):
        SessionWriter(tmp_path / "missing" / "no-disturb-s-csrt.mcap", metadata=meta).open()
    with pytest.raises(RecorderError, match="must end in .mcap"):
        SessionWriter(tmp_path / "x.bag", metadata=meta)
    bad = dict(meta, acquisition=dict(meta["acquisition"], tracker="YOLO"))
    with pytest.raises(RecorderError, match="session metadata invalid at acquisition/tracker"):
        SessionWriter(tmp_path / "no-disturb-s-csrt.mcap", metadata=bad)
    with pytest.raises(RecorderError, match="'csrt-no-s.mcap' is not an acquisition name"):
        SessionWriter(tmp_path / "csrt-no-s.mcap", metadata=meta)
    with pytest.raises(RecorderError, match="metadata says acquisition name 'no-disturb-s-csrt"):
        SessionWriter(tmp_path / "no-disturb-l-csrt.mcap", metadata=meta)
    w = SessionWriter(tmp_path / "no-disturb-s-csrt.mcap", metadata=meta)
    with pytest.raises(RecorderError, match="before open"):
        w.submit(R.EventRecord(T0, "mark", -1))
    assert not list(tmp_path.iterdir())


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes into read-only folders")
def test_read_only_folder(tmp_path: Path) -> None:
    folder = tmp_path / "ro"
    folder.mkdir()
    folder.chmod(0o555)
    try:
        with pytest.raises(RecorderError, match="cannot record .* Permission denied"):
            SessionWriter(folder / "no-disturb-s-csrt.mcap", metadata=sample_metadata()).open()
    finally:
        folder.chmod(0o755)


def test_finish_is_idempotent_and_stats_count(tmp_path: Path) -> None:
    w = SessionWriter(tmp_path / "no-disturb-s-csrt.mcap", metadata=sample_metadata()).open()
    for r in session_extras(T0) + frame_records(0, T0, make_jpeg(0)):
        w.submit(r)
    p1 = w.finish()
    assert w.finish() == p1 and not w.part_path.exists()
    s = w.stats
    assert (s.records, s.frames, s.drops, s.queued) == (9, 1, 0, 0)
    assert s.bytes == p1.stat().st_size
    assert w.submit(R.EventRecord(T0, "mark", -1)) is False  # after finish: refused


def test_a_bad_record_is_dropped_and_said_so_not_the_end_of_the_session(tmp_path: Path) -> None:
    w = SessionWriter(
        tmp_path / "no-disturb-s-csrt.mcap", metadata=sample_metadata(), clock=StepClock()
    ).open()
    jpeg = make_jpeg(0)
    w.submit(R.FrameRecord(0, T0, "jpeg", jpeg, 320, 240))
    w.submit(R.FrameRecord(1, T0 + DT, "png?", jpeg, 320, 240))  # not a format we record
    w.submit(R.ImuRecord(-5, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0))  # a stamp before the epoch
    w.submit(R.FrameRecord(2, T0 + 2 * DT, "jpeg", jpeg, 320, 240))
    path = w.finish()
    assert w.stats.drops == 1 and w.error is None
    with open_recording(path) as rec:
        seqs = [f.seq for f in rec.records(["/camera/image/compressed"])]
        (drop,) = [e for e in rec.records(["/lock/event"]) if e.kind == "drop"]
        assert rec.topics["/vehicle/imu"][1] == 1
    assert seqs == [0, 2]
    assert "unknown format 'png?'" in json.loads(drop.detail)["reason"]


def test_an_unwritable_folder_is_one_line_and_leaves_nothing(tmp_path: Path) -> None:
    # what open() raises in a read-only folder; injected, so it runs as root too
    def refuse(path: Path) -> object:
        raise PermissionError(13, "Permission denied", str(path))

    w = SessionWriter(
        tmp_path / "no-disturb-s-csrt.mcap", metadata=sample_metadata(), opener=refuse
    )
    with pytest.raises(
        RecorderError, match=r"cannot record no-disturb-s-csrt.mcap in .*: Permission denied$"
    ):
        w.open()
    assert not list(tmp_path.iterdir())


class SlowConverter(GatedConverter):
    """A writer slower than the stream (a slow disk): 3 ms a record."""

    def messages(self, record: object) -> list:
        time.sleep(0.003)
        return self.inner.messages(record)


def test_sustained_overload_is_reported_while_recording(tmp_path: Path) -> None:
    w = SessionWriter(
        tmp_path / "no-disturb-s-csrt.mcap",
        metadata=sample_metadata(),
        queue_size=4,
        chunk_seconds=0.2,
        converter=SlowConverter(),
    ).open()
    jpeg = make_jpeg(0)
    seq = 0
    end = time.monotonic() + 1.0
    while time.monotonic() < end:
        w.submit(R.FrameRecord(seq, T0 + seq * DT, "jpeg", jpeg, 320, 240))
        seq += 1
        time.sleep(0.0005)
    last_submit = time.time_ns()
    path = w.finish()
    with open_recording(path) as rec:
        drops = [
            (m.log_time, json.loads(rec.deserialize(m.data, m.typename).detail))
            for m in rec.raw(["/lock/event"])
        ]
        log_times = [m.log_time for m in rec.raw()]
        kept = rec.topics["/camera/image/compressed"][1]
    assert w.stats.drops > 0 and kept + w.stats.drops == seq
    assert sum(d["dropped"] for _, d in drops) == w.stats.drops
    assert len(drops) >= 2 and drops[0][0] < last_submit  # reported during the overload
    with open(path, "rb") as f:  # file order is log-time order (what a stream reader sees)
        from mcap.reader import NonSeekingReader

        stream = [m.log_time for _, _, m in NonSeekingReader(f).iter_messages(log_time_order=False)]
    assert stream == sorted(log_times)


def _write_by_log_time(path: Path) -> bytes:
    """40 frames 100 ms apart in log time (an injected clock, as the bench's virtual one)."""
    now = [T0]
    w = SessionWriter(
        path,
        metadata=sample_metadata(),
        chunk_seconds=1.0,
        clock=lambda: now[0],
        chunk_by_log_time=True,
    ).open()
    try:
        for seq in range(40):
            now[0] = T0 + seq * 100_000_000
            for r in frame_records(seq, now[0], make_jpeg(seq)):
                assert w.submit(r)
    finally:
        w.finish()
    return path.read_bytes()


def test_chunks_close_by_log_time_and_the_same_records_are_the_same_file(tmp_path: Path) -> None:
    """The bench's recordings: chunks close every chunk_seconds of the records' log time,
    never by the wall clock, so a run gives the same bytes however fast it was written."""
    (tmp_path / "a").mkdir()
    (tmp_path / "b").mkdir()
    first = _write_by_log_time(tmp_path / "a" / "no-disturb-s-csrt.mcap")
    assert first == _write_by_log_time(tmp_path / "b" / "no-disturb-s-csrt.mcap")
    with open(tmp_path / "a" / "no-disturb-s-csrt.mcap", "rb") as f:
        summary = SeekingReader(f).get_summary()
    assert summary is not None
    spans = [(c.message_start_time - T0, c.message_end_time - T0) for c in summary.chunk_indexes]
    # 0-3.9 s of log time, each closed by the first record written 1 s past its first
    assert [s for s, _ in spans] == [0, 1_000_000_000, 2_000_000_000, 3_000_000_000], spans
    assert all(end - start <= 1_000_000_000 for start, end in spans), spans
