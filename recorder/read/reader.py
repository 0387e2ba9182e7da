"""Read a recording back (finished or truncated) into ``recorder.records`` again.

What replay, export, ``rovlock info`` and the dataset tools use::

    with open_recording("recordings/no-disturb-s-csrt.mcap") as rec:
        rec.metadata                    # the session metadata (schema/session.schema.json)
        rec.topics                      # {"/lock/track": ("rovlock_msgs/msg/Track", 812), ...}
        for record in rec.records(["/camera/image/compressed", "/lock/track"]):
            ...                         # FrameRecord, TrackRecord, ... in log-time order

A finished file is opened through its summary (mcap's seeking reader) and read chunk by
chunk in file order, each chunk parsed at once: the writer keeps ``log_time``
non-decreasing in file order (stamped under its submit lock, written by one thread), so
its chunks only touch in log time and file order is log-time order, ties included, the
order mcap's merge of the chunk indexes gives at ~4x the cost (perf/perf_recorder.py,
``read_finished``).  The open checks the chunk indexes: a file whose chunks overlap in log
time (another writer) is read through mcap's merge, and a chunk unsorted inside is
sorted.  A ``.part`` left by a crash, or any file without a valid footer, is read as a
stream (``truncated`` is True) by ``recorder.read.scan.Scan`` (``recorder.read.opening``), which
stops cleanly at the first incomplete record and steps over a damaged chunk; what is
before it is all there, in file order, which is log-time order for the writer's files.

Damage is found wherever the file is read (``recorder.read.integrity``): the summary's and the
attachments' CRCs at open, each chunk's CRC and header when it is parsed.  A damaged part
goes into ``damage`` (a list of ``Damage``: what, where, the log-time range, why); by
default reading a damaged chunk raises ``DamagedError`` (one line, exit 1), and with
``skip_damaged=True`` its messages are left out and reading goes on.  ``verify()`` checks
every chunk without decoding anything.

``records()`` inverts ``recorder.convert``: header stamps become ``stamp_ns``, the MCAP
message sequence of a camera message is the frame's ``seq`` (the writer puts it there),
the JPEG's own size gives a frame's width and height (an H.264 frame takes the size from
the session's ``video`` metadata or the first camera info).  Two things do not come back
bit for bit: ``ImuRecord`` angles are recomputed from the recorded quaternion (rounding
in the last bits), and ``ImuRecord.time_boot_ms`` is 0 (sensor_msgs/Imu has no field for
it; the raw ATTITUDE is on /vehicle/mavlink).  /lock/annotations has no record type (it
is derived from /lock/deviation) and is only in ``messages()``.
"""

from __future__ import annotations

import os
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import Any

from mcap.reader import SeekingReader
from mcap.records import Channel, ChunkIndex, Message, Schema

from recorder.errors import DamagedError, RecorderError
from recorder.formats import CAMERA_TOPICS
from recorder.read.decode import BUILDERS, RawMessage, jpeg_size, parse_records, rpy_from_quaternion
from recorder.read.integrity import ChunkDamaged, Damage, chunk_records
from recorder.read.opening import AttachmentData, Opened
from recorder.read.scan import MAGIC, Scan
from recorder.typestore import METADATA_NAME, get_typestore

__all__ = [
    "CAMERA_TOPICS",
    "AttachmentData",
    "Damage",
    "RawMessage",
    "Recording",
    "jpeg_size",
    "open_recording",
    "rpy_from_quaternion",
]


class Recording(Opened):
    """An open recording; see the module docstring.  Use ``open_recording``."""

    def __init__(self, path: Path, *, strict: bool = True) -> None:
        super().__init__(path)
        if strict and METADATA_NAME not in self.all_metadata:
            self.close()
            bad = next((d for d in self.damage if d.name == METADATA_NAME), None)
            if bad is not None:
                msg = f"{path.name} is damaged: {bad.describe()}"
                raise DamagedError(msg)
            msg = f"{path.name} is not a rovlock recording (no {METADATA_NAME} metadata)"
            raise RecorderError(msg)
        self.metadata: dict[str, Any] = self.all_metadata.get(METADATA_NAME, {})
        if self.data_crc_mismatch is not None:
            self._place_data_crc(*self.data_crc_mismatch)

    def _place_data_crc(self, at: int, stored: int, got: int) -> None:
        """The data section's CRC does not match: damage the other checks name explains
        it (every chunk is checked now); else it is damage of its own, in bytes no other
        check covers (a message index, the stats metadata of an older file, padding)."""
        if not any(d.what in ("chunk", "metadata", "attachment") for d in self.damage):
            self.verify()
        if not any(d.what in ("chunk", "metadata", "attachment") for d in self.damage):
            why = (
                f"CRC mismatch (stored 0x{stored:08x}, computed 0x{got:08x}): a byte outside "
                "the chunks, metadata and attachments changed (a message index?)"
            )
            self._damaged(Damage("data", at, 0, 0, why))

    # -- reading ------------------------------------------------------------------------
    def attachments(self) -> list[AttachmentData]:
        return list(self._attachments)

    def raw(
        self, topics: Iterable[str] | None = None, *, skip_damaged: bool = False
    ) -> Iterator[RawMessage]:
        """Every message as stored, in log-time order (file order for a truncated file);
        a damaged chunk raises ``DamagedError``, or is left out with ``skip_damaged``."""
        wanted = None if topics is None else set(topics)
        if self._fh is None:
            msg = f"{self.path.name}: the recording is closed"
            raise RecorderError(msg)
        # a handle of its own per iteration, so that iterations may nest or interleave
        with open(self.path, "rb") as fh:
            if self._chunks is not None:
                yield from self._raw_chunks(fh, wanted, self._chunks, skip_damaged)
            elif self._seeking is not None:
                yield from self._raw_merged(fh, wanted, skip_damaged)
            else:
                yield from self._raw_stream(fh, wanted, skip_damaged)

    def _raw_chunks(
        self, fh: Any, wanted: set[str] | None, chunks: list[ChunkIndex], skip: bool
    ) -> Iterator[RawMessage]:
        """The chunks in file order, each checked and parsed at once: the chunks do not
        overlap in log time (checked at open), and a chunk whose messages are not in
        log-time order is sorted (stable, so ties keep file order, as mcap's merge)."""
        channels = self._channels
        ids = None if wanted is None else {c for c, (t, _) in channels.items() if t in wanted}
        for n, ci in enumerate(chunks):
            if (
                ids is not None
                and ci.message_index_offsets
                and ids.isdisjoint(ci.message_index_offsets)
            ):
                continue  # none of the wanted topics in this chunk (from its message index)
            out = self._chunk(fh, n, ci, ids, skip)
            if out and any(out[i].log_time > out[i + 1].log_time for i in range(len(out) - 1)):
                out.sort(key=lambda m: m.log_time)
            yield from out

    def _chunk(
        self, fh: Any, n: int, ci: ChunkIndex, ids: set[int] | None, skip: bool
    ) -> list[RawMessage]:
        """The messages of chunk ``n`` ([] when it is damaged and ``skip``)."""
        try:
            if ci.chunk_start_offset + ci.chunk_length > self.size:
                msg = "its index points past the end of the file"
                raise ChunkDamaged(msg)
            fh.seek(ci.chunk_start_offset)
            buf, start, size = chunk_records(fh.read(ci.chunk_length), ci)
            out = parse_records(buf, start, size, ids, self._channels)
            if out is None:
                msg = "its records do not add up (a bad record length inside)"
                raise ChunkDamaged(msg)
            return out
        except ChunkDamaged as exc:
            d = Damage(
                "chunk",
                ci.chunk_start_offset,
                ci.message_start_time,
                ci.message_end_time,
                str(exc),
                chunk=n,
            )
            self._damaged(d, skip=skip)
            return []

    def _raw_merged(self, fh: Any, wanted: set[str] | None, skip: bool) -> Iterator[RawMessage]:
        """Chunks that overlap in log time (not a file of our writer): mcap's merge, with
        its CRC checks; a damaged chunk ends the read (the merge cannot step over it)."""
        reader = SeekingReader(fh, validate_crcs=True, record_size_limit=self.size)
        topics = None if wanted is None else sorted(wanted)
        try:
            for _schema, channel, m in reader.iter_messages(topics=topics, log_time_order=True):
                typename = self._channels.get(channel.id, (channel.topic, ""))[1]
                yield RawMessage(
                    channel.topic, typename, m.log_time, m.publish_time, m.sequence, m.data
                )
        except Exception as exc:  # noqa: BLE001 - any failure of the merge is damage here
            why = f"{type(exc).__name__}: {exc}; the rest of the file was not read"
            self._damaged(Damage("chunk", -1, 0, 0, why), skip=skip)

    def _raw_stream(self, fh: Any, wanted: set[str] | None, skip: bool) -> Iterator[RawMessage]:
        chunk_damage = [d for d in self.damage if d.what == "chunk"]
        if chunk_damage and not skip:  # the open's scan found them all
            self._damaged(chunk_damage[0], skip=False)
        channels: dict[int, tuple[str, str]] = {}
        schemas: dict[int, str] = {}
        for rec in Scan(fh, self.size):
            if isinstance(rec, Message):
                topic, typename = channels.get(rec.channel_id, ("", ""))
                if topic and (wanted is None or topic in wanted):
                    yield RawMessage(
                        topic, typename, rec.log_time, rec.publish_time, rec.sequence, rec.data
                    )
            elif isinstance(rec, Schema):
                schemas[rec.id] = rec.name
            elif isinstance(rec, Channel):
                channels.setdefault(rec.id, (rec.topic, schemas.get(rec.schema_id, "")))

    def verify(self) -> list[Damage]:
        """Check every chunk (header and CRC) without decoding a message; every damaged
        part found, also those found at open (a stream read checked them all then)."""
        if self._all_chunks and self._chunks is None:
            for _ in self.raw(skip_damaged=True):
                pass  # mcap's merge checks the CRCs
        elif self._all_chunks:
            with open(self.path, "rb") as fh:
                for n, ci in enumerate(self._all_chunks):
                    self._chunk(fh, n, ci, set(), True)
        return list(self.damage)

    def messages(
        self, topics: Iterable[str] | None = None, *, skip_damaged: bool = False
    ) -> Iterator[tuple[str, str, int, bytes]]:
        """(topic, typename, log_time, raw CDR) for export."""
        for m in self.raw(topics, skip_damaged=skip_damaged):
            yield m.topic, m.typename, m.log_time, m.data

    def deserialize(self, data: bytes, typename: str) -> Any:
        """A rosbags message object from raw CDR, with the recording's embedded schemas."""
        return self._typestore(typename).deserialize_cdr(data, typename)

    def records(
        self, topics: Iterable[str] | None = None, *, skip_damaged: bool = False
    ) -> Iterator[Any]:
        """The recorded records again (see the module docstring), in log-time order; a
        message that does not decode is damage (raised, or left out with skip_damaged)."""
        for m in self.raw(topics, skip_damaged=skip_damaged):
            build = BUILDERS.get(m.typename)
            if build is None:
                continue
            try:
                msg = self.deserialize(m.data, m.typename)
            except Exception as exc:  # noqa: BLE001 - bad bytes in a message: one line
                why = f"a {m.typename} does not decode ({exc})"
                self._damaged(
                    Damage("message", -1, m.log_time, m.log_time, why, name=m.topic),
                    skip=skip_damaged,
                )
                continue
            yield build(self, m, msg)

    def video_size(self) -> tuple[int, int]:
        """The camera size from the session metadata or the first camera info; (0, 0)."""
        if self._video_size is None:
            video = self.metadata.get("video") or {}
            size = (int(video.get("width", 0) or 0), int(video.get("height", 0) or 0))
            if not all(size) and "/camera/camera_info" in self.topics:
                for m in self.raw(["/camera/camera_info"], skip_damaged=True):
                    info = self.deserialize(m.data, m.typename)
                    size = (int(info.width), int(info.height))
                    break
            self._video_size = size
        return self._video_size

    def _typestore(self, typename: str) -> Any:
        store = get_typestore()
        if typename in store.fielddefs:
            return store
        if self._store is None:  # a type we do not define: use the file's own schemas
            from rosbags.typesys import get_types_from_msg
            from rosbags.typesys import get_typestore as rosbags_store

            from recorder.typestore import BASE_STORE

            self._store = rosbags_store(BASE_STORE)
            for name, text in self.schemas.items():
                try:
                    self._store.register(get_types_from_msg(text, name))
                except Exception:  # noqa: BLE001 - a schema we cannot parse: skip it
                    continue
        return self._store

    # -- lifecycle ----------------------------------------------------------------------
    def __enter__(self) -> Recording:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def open_recording(path: str | os.PathLike[str], *, strict: bool = True) -> Recording:
    """Open a recording; RecorderError with a one-line reason when it cannot be read
    (``DamagedError`` when what makes it a recording is damaged).

    ``strict=False`` accepts any ``ros2`` MCAP file (no ``rovlock.session`` metadata).
    """
    p = Path(path)
    if not p.exists():
        msg = f"{p} does not exist"
        raise RecorderError(msg)
    if not p.is_file():
        msg = f"{p} is not a file"
        raise RecorderError(msg)
    try:
        with open(p, "rb") as f:
            magic = f.read(len(MAGIC))
    except OSError as exc:
        msg = f"cannot read {p}: {exc.strerror or exc}"
        raise RecorderError(msg) from None
    if not magic:
        msg = f"{p} is empty"
        raise RecorderError(msg)
    if magic != MAGIC:
        msg = f"{p} is not an MCAP file (no MCAP magic at its start)"
        raise RecorderError(msg)
    return Recording(p, strict=strict)
