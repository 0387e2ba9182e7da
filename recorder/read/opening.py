"""Opening a recording: its summary, metadata and attachments checked, or a stream scan.

``Opened`` holds what ``recorder.read.reader.Recording`` knows of a file once it is open: the
channels, schemas, metadata, attachments, message counts and times, and the damage found
so far (``recorder.read.integrity``).  A finished file is opened through its summary (after
the footer's CRC of it is checked), its metadata and attachments read through their
indexes with every length checked; a file without a usable summary is scanned as a
stream (``recorder.read.scan.Scan``), which checks every chunk on the way.
"""

from __future__ import annotations

import io
import json
import os
import struct
from pathlib import Path
from typing import Any, NamedTuple

from mcap.data_stream import ReadDataStream
from mcap.exceptions import McapError
from mcap.reader import SeekingReader
from mcap.records import Attachment, Channel, ChunkIndex, Header, Message, Metadata, Schema

from recorder.errors import DamagedError, RecorderError
from recorder.files import STAGING_SUFFIX
from recorder.read import integrity
from recorder.read.integrity import (
    ChunkDamaged,
    Damage,
    check_attachment,
    check_footer,
    data_section_crc,
    read_indexed,
)
from recorder.read.scan import Scan
from recorder.typestore import METADATA_NAME, checksum_problem, metadata_from_mcap

#: data-section CRC results of files opened in this process (see ``Opened._data_crc``)
_DATA_CRCS: dict[tuple[Any, ...], tuple[int, int, int]] = {}

CORRUPT = (
    ChunkDamaged,
    McapError,
    struct.error,
    UnicodeDecodeError,
    ValueError,
    OverflowError,
    IndexError,
)


class AttachmentData(NamedTuple):
    name: str
    media_type: str
    log_time: int
    create_time: int
    data: bytes


class Opened:
    """An open recording file: see the module docstring (``Recording`` reads it)."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self.size = path.stat().st_size
        self._fh: Any = open(path, "rb")
        self._channels: dict[int, tuple[str, str]] = {}  # id -> (topic, typename)
        self.channel_metadata: dict[str, dict[str, str]] = {}
        self.schemas: dict[str, str] = {}  # typename -> ros2msg text
        self.all_metadata: dict[str, dict[str, Any]] = {}
        self._attachments: list[AttachmentData] = []
        self.topics: dict[str, tuple[str, int]] = {}
        self.start_ns = 0
        self.end_ns = 0
        self.profile = ""
        self.truncated = False
        self.stopped = ""  # why a stream read stopped early ("" when it read to the end)
        self.salvaged_bytes = self.size
        self.damage: list[Damage] = []
        self._seen: set[tuple[str, int, str]] = set()
        self._seeking: SeekingReader | None = None
        self._all_chunks: list[ChunkIndex] = []  # file order
        self._chunks: list[ChunkIndex] | None = None  # set when file order is log-time order
        self._video_size: tuple[int, int] | None = None
        self._store: Any = None
        # the data section's CRC did not match: (DataEnd offset, stored, computed)
        self.data_crc_mismatch: tuple[int, int, int] | None = None
        try:
            self._open()
        except BaseException:
            self.close()
            raise

    def close(self) -> None:
        fh, self._fh = self._fh, None
        if fh is not None:
            fh.close()

    @property
    def damaged(self) -> bool:
        return bool(self.damage)

    # -- opening ------------------------------------------------------------------------
    def _open(self) -> None:
        start, why = check_footer(self._fh, self.size)
        summary = None
        if start > 0:
            self._fh.seek(0)  # the reader checks the magic where the handle is
            reader = SeekingReader(self._fh, record_size_limit=self.size)
            try:
                summary = reader.get_summary()
            except CORRUPT as exc:
                why = f"does not parse ({exc})"
        cut = why.startswith("no MCAP magic at the end")  # a crash, not damage
        if why and not cut:
            self._damaged(Damage("summary", max(start, -1), 0, 0, f"{why}; read as a stream"))
        if summary is None:
            self._open_stream(cut)
            return
        self._seeking = reader
        self._all_chunks = sorted(summary.chunk_indexes, key=lambda ci: ci.chunk_start_offset)
        self._chunks = _file_ordered_chunks(self._all_chunks)
        self.truncated = self.path.name.endswith(STAGING_SUFFIX)
        try:
            self._set_profile(reader.get_header())
        except CORRUPT as exc:
            msg = f"{self.path.name} is damaged: its MCAP header does not parse ({exc})"
            raise DamagedError(msg) from None
        for schema in summary.schemas.values():
            self.schemas[schema.name] = schema.data.decode(errors="replace")
        names = {sid: s.name for sid, s in summary.schemas.items()}
        counts = summary.statistics.channel_message_counts if summary.statistics else {}
        for cid, ch in summary.channels.items():
            self._add_channel(ch, names.get(ch.schema_id, ""))
            topic, typename = self._channels[cid]
            self._count(topic, typename, counts.get(cid, 0))
        if summary.statistics:
            self.start_ns = summary.statistics.message_start_time
            self.end_ns = summary.statistics.message_end_time
        for mi in summary.metadata_indexes:
            self._read_indexed(mi.offset, mi.length, 0x0C, mi.name)
        for ai in summary.attachment_indexes:
            self._read_indexed(ai.offset, ai.length, 0x09, ai.name)
        at, stored, got = self._data_crc(start)
        if stored != got:
            self.data_crc_mismatch = (at, stored, got)

    def _data_crc(self, start: int) -> tuple[int, int, int]:
        """``data_section_crc`` of this file, remembered per process for the same file
        unchanged (path, inode, size, mtime): replay opens one recording several times."""
        st = os.fstat(self._fh.fileno())
        key = (str(self.path.resolve()), st.st_ino, st.st_size, st.st_mtime_ns, start)
        if integrity.CHECK_CRC and key in _DATA_CRCS:
            return _DATA_CRCS[key]
        got = data_section_crc(self._fh, start)
        if integrity.CHECK_CRC:
            _DATA_CRCS[key] = got
            while len(_DATA_CRCS) > 64:
                _DATA_CRCS.pop(next(iter(_DATA_CRCS)))
        return got

    def _read_indexed(self, offset: int, length: int, opcode: int, name: str) -> None:
        """One metadata (0x0C) or attachment (0x09) record from its index, checked."""
        kind = "metadata" if opcode == 0x0C else "attachment"
        try:
            raw = read_indexed(self._fh, self.size, offset, length, opcode)
            stream = ReadDataStream(io.BytesIO(raw[9:]))
            if opcode == 0x09:
                check_attachment(raw)
                att = Attachment.read(stream)
                got = att.name
            else:
                meta = Metadata.read(stream)
                got = meta.name
            if got != name:
                msg = f"its name {got!r} is not the indexed {name!r}"
                raise ChunkDamaged(msg)
            if opcode == 0x09:
                self._attachments.append(self._attachment(att))
            else:
                self._add_metadata(meta)
        except CORRUPT as exc:
            self._damaged(Damage(kind, offset, 0, 0, str(exc) or type(exc).__name__, name=name))

    def _add_metadata(self, meta: Metadata) -> None:
        bad = checksum_problem(meta.metadata)
        if bad:
            raise ChunkDamaged(bad)
        if meta.name == METADATA_NAME:  # the writer stores every value as JSON text
            for key, value in meta.metadata.items():
                try:
                    json.loads(value)
                except ValueError:
                    msg = f"its value {key!r} is not JSON (the writer's always is)"
                    raise ChunkDamaged(msg) from None
        self.all_metadata[meta.name] = metadata_from_mcap(meta.metadata)

    def _open_stream(self, cut: bool) -> None:
        scan = Scan(self._fh, self.size)
        schemas: dict[int, str] = {}
        first = last = None
        for rec in scan:
            if isinstance(rec, Message):
                topic, typename = self._channels.get(rec.channel_id, ("", ""))
                if topic:
                    self._count(topic, typename, 1)
                    first = rec.log_time if first is None else min(first, rec.log_time)
                    last = rec.log_time if last is None else max(last, rec.log_time)
            elif isinstance(rec, Schema):
                schemas[rec.id] = rec.name
                self.schemas[rec.name] = rec.data.decode(errors="replace")
            elif isinstance(rec, Channel):
                if rec.id not in self._channels:
                    self._add_channel(rec, schemas.get(rec.schema_id, ""))
                    self._count(rec.topic, self._channels[rec.id][1], 0)
            elif isinstance(rec, Metadata):
                try:
                    self._add_metadata(rec)
                except ChunkDamaged as exc:
                    self._damaged(Damage("metadata", -1, 0, 0, str(exc), name=rec.name))
            elif isinstance(rec, Attachment):
                self._attachments.append(self._attachment(rec))
            elif isinstance(rec, Header):
                self._set_profile(rec)
        if scan.header is None:
            msg = f"{self.path.name} is not an MCAP file ({scan.stopped or 'no header record'})"
            raise RecorderError(msg)
        for d in scan.damage:
            self._damaged(d)
        if scan.data_crc_mismatch is not None:
            self.data_crc_mismatch = scan.data_crc_mismatch
        self.truncated = cut or self.path.name.endswith(STAGING_SUFFIX) or not scan.complete
        self.stopped = "" if scan.complete else scan.stopped
        self.salvaged_bytes = scan.salvaged_bytes
        self.start_ns, self.end_ns = first or 0, last or 0

    def _set_profile(self, header: Header) -> None:
        self.profile = header.profile
        if header.profile != "ros2":
            msg = f"{self.path.name} is not a rovlock recording (MCAP profile {header.profile!r})"
            raise RecorderError(msg)

    def _add_channel(self, ch: Channel, typename: str) -> None:
        self._channels[ch.id] = (ch.topic, typename)
        self.channel_metadata[ch.topic] = dict(ch.metadata)

    def _count(self, topic: str, typename: str, n: int) -> None:
        _, count = self.topics.get(topic, (typename, 0))
        self.topics[topic] = (typename, count + n)

    @staticmethod
    def _attachment(att: Attachment) -> AttachmentData:
        return AttachmentData(att.name, att.media_type, att.log_time, att.create_time, att.data)

    def _damaged(self, d: Damage, *, skip: bool = True) -> None:
        """Note a damaged part (once); raise ``DamagedError`` unless ``skip``."""
        key = (d.what, d.offset, d.name)
        if key not in self._seen:
            self._seen.add(key)
            self.damage.append(d)
        if not skip:
            msg = f"{self.path.name} is damaged: {d.describe(self.start_ns)}"
            raise DamagedError(msg)


def _file_ordered_chunks(ordered: list[ChunkIndex]) -> list[ChunkIndex] | None:
    """The chunk indexes (in file order) when no chunk starts before an earlier one ends
    (in log time), so reading them in file order is reading in log-time order; else None.

    Our writer stamps log times non-decreasing under its submit lock, writes them in that
    order from one thread and closes chunks in sequence, so its chunks only touch.
    """
    if not ordered:
        return None
    end = 0
    for ci in ordered:
        if ci.message_start_time < end:
            return None
        end = max(end, ci.message_end_time)
    return ordered
