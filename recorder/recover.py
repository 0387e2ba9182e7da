"""Salvage a truncated MCAP recording (``NAME.mcap.part``) into a valid, indexed file.

A crash (SIGKILL, power cut, full disk) leaves a ``.part`` file without its
summary and footer, and possibly with half a record at the end.  The mcap
reader can read such a file only as a stream, and has no recover function, so
``recover`` walks it record by record with mcap's record classes, stops cleanly
at the first record that is incomplete or corrupt (a chunk whose CRC does not
match, an impossible opcode or length), and writes everything before it --
header profile, schemas, channels, messages with their log and publish times
and sequence numbers, metadata and attachments -- to a new file with chunk
indexes, statistics and a summary.  A ``rovlock.recovery`` metadata record says
what was salvaged from what.

The source is only read; the output is written as ``OUT.recovering`` and then linked
to ``OUT``, and is never put over an existing file.
"""

from __future__ import annotations

import io
import os
import struct
import time
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from mcap.data_stream import ReadDataStream
from mcap.exceptions import McapError
from mcap.opcode import Opcode
from mcap.records import Attachment, Channel, Chunk, Header, Message, Metadata, Schema
from mcap.stream_reader import CRCValidationError, breakup_chunk
from mcap.writer import CompressionType, IndexType, Writer

from recorder.errors import RecorderError
from recorder.files import create_exclusive, publish
from recorder.typestore import metadata_to_mcap
from recorder.writer import PART_SUFFIX

MAGIC = b"\x89MCAP0\r\n"
RECOVERY_METADATA = "rovlock.recovery"
RECOVERING_SUFFIX = ".recovering"
_VALID_OPCODES = {int(op) for op in Opcode}


@dataclass
class RecoveryReport:
    """What ``recover`` salvaged."""

    source: Path
    output: Path
    source_bytes: int
    salvaged_bytes: int = 0  # offset just past the last complete record used
    complete: bool = False  # the source had its data end (it was not truncated)
    stopped: str = ""  # why reading stopped early ("" when complete)
    messages: int = 0
    chunks: int = 0
    schemas: int = 0
    channels: int = 0
    metadata: int = 0
    attachments: int = 0
    first_log_time: int = 0
    last_log_time: int = 0
    topics: dict[str, int] = field(default_factory=dict)

    @property
    def lost_bytes(self) -> int:
        return self.source_bytes - self.salvaged_bytes

    def summary(self) -> str:
        span = (self.last_log_time - self.first_log_time) / 1e9 if self.messages else 0.0
        state = "complete" if self.complete else f"truncated ({self.stopped})"
        return (
            f"{self.source.name}: {state}; salvaged {self.messages} messages on "
            f"{len(self.topics)} topics ({span:.1f} s), {self.metadata} metadata, "
            f"{self.attachments} attachments; {self.salvaged_bytes} of {self.source_bytes} "
            f"bytes used -> {self.output}"
        )


def default_output(source: Path) -> Path:
    """``NAME.mcap.part`` -> ``NAME.mcap``; any other name -> ``NAME.recovered.mcap``."""
    if source.name.endswith(PART_SUFFIX) and len(source.name) > len(PART_SUFFIX):
        return source.with_name(source.name[: -len(PART_SUFFIX)])
    stem = source.name.removesuffix(".mcap")
    return source.with_name(f"{stem}.recovered.mcap")


def recover(
    source: str | os.PathLike[str], output: str | os.PathLike[str] | None = None
) -> RecoveryReport:
    """Salvage ``source`` into ``output`` (default: see ``default_output``)."""
    src = Path(source)
    out = Path(output) if output is not None else default_output(src)
    _check_paths(src, out)
    size = src.stat().st_size
    report = RecoveryReport(source=src, output=out, source_bytes=size)
    # not OUT.part: for the default output that is the source itself
    tmp = out.with_name(out.name + RECOVERING_SUFFIX)
    fh = create_exclusive(tmp, cannot=f"cannot write {tmp}",
                          taken=f"{tmp} exists already; remove it or choose another output with -o")
    try:
        with fh, open(src, "rb") as inp:
            _Salvage(inp, fh, report).run()
            fh.flush()
            os.fsync(fh.fileno())
    except BaseException as exc:
        tmp.unlink(missing_ok=True)
        if isinstance(exc, OSError):
            msg = f"cannot recover {src.name}: {exc.strerror or exc}"
            raise RecorderError(msg, status=1) from None
        raise
    publish(tmp, out)
    return report


def _check_paths(src: Path, out: Path) -> None:
    if not src.exists():
        msg = f"{src} does not exist"
        raise RecorderError(msg)
    if not src.is_file():
        msg = f"{src} is not a file"
        raise RecorderError(msg)
    if src.stat().st_size == 0:
        msg = f"{src} is empty: nothing to recover"
        raise RecorderError(msg)
    with open(src, "rb") as f:
        if f.read(len(MAGIC)) != MAGIC:
            msg = f"{src} is not an MCAP file (no MCAP magic at its start)"
            raise RecorderError(msg)
    if not out.name.endswith(".mcap"):
        msg = f"{out}: the output name must end in .mcap"
        raise RecorderError(msg)
    if out.exists():
        msg = f"{out} exists already; it is never overwritten (choose another with -o)"
        raise RecorderError(msg)
    if out.resolve() == src.resolve():
        msg = f"{out} is the source itself; choose another output with -o"
        raise RecorderError(msg)
    if not out.parent.is_dir():
        msg = f"folder {out.parent} does not exist"
        raise RecorderError(msg)


class Scan:
    """Walk a possibly truncated MCAP file record by record, stopping cleanly at damage.

    Iterating yields the records of the data section in file order -- ``Header``,
    ``Schema``, ``Channel``, ``Message`` (also those inside chunks), ``Metadata``,
    ``Attachment`` -- and never raises for a truncated or corrupt tail: it records in
    ``stopped`` why it stopped and in ``salvaged_bytes`` how far it got.  Chunks are
    all or nothing (their CRC is checked).  Shared by ``recover`` and the reader.
    """

    def __init__(self, inp: Any, size: int) -> None:
        self.inp = inp
        self.size = size
        self.salvaged_bytes = 0
        self.complete = False
        self.stopped = ""
        self.chunks = 0
        self.header: Header | None = None

    def __iter__(self) -> Iterator[Any]:
        self.inp.seek(0)
        if self.inp.read(len(MAGIC)) != MAGIC:
            self.stopped = "no MCAP magic at the start"
            return
        offset = self.salvaged_bytes = len(MAGIC)
        while True:
            head = self.inp.read(9)
            if len(head) < 9:
                self._stop(
                    offset, "the file ends inside a record header" if head else "no data end"
                )
                return
            opcode, length = struct.unpack("<BQ", head)
            if opcode not in _VALID_OPCODES or opcode == 0:
                self._stop(offset, f"invalid record opcode 0x{opcode:02x} at byte {offset}")
                return
            if offset + 9 + length > self.size:
                self._stop(offset, f"the last record ({_name(opcode)}) is incomplete")
                return
            body = self.inp.read(length)
            try:
                records, done = self._records(opcode, body)
            except (McapError, CRCValidationError, struct.error, UnicodeDecodeError,
                    ValueError) as exc:  # fmt: skip
                self._stop(offset, f"corrupt {_name(opcode)} record at byte {offset}: {exc}")
                return
            offset += 9 + length
            self.salvaged_bytes = offset
            yield from records
            if done:
                self.complete = True
                return

    def _stop(self, offset: int, reason: str) -> None:
        self.salvaged_bytes = offset
        self.stopped = reason

    def _records(self, opcode: int, body: bytes) -> tuple[list[Any], bool]:
        """The records of one top-level record; True at the end of the data section."""
        stream = ReadDataStream(io.BytesIO(body))
        if opcode == Opcode.HEADER:
            if self.header is not None:
                msg = "a second MCAP header"
                raise ValueError(msg)
            self.header = Header.read(stream)
            return [self.header], False
        if self.header is None:
            msg = "the first record is not the MCAP header"
            raise ValueError(msg)
        if opcode == Opcode.CHUNK:
            records = breakup_chunk(Chunk.read(stream), validate_crc=True)  # all or nothing
            self.chunks += 1
            return [r for r in records if isinstance(r, (Schema, Channel, Message))], False
        if opcode == Opcode.SCHEMA:
            return [Schema.read(stream)], False
        if opcode == Opcode.CHANNEL:
            return [Channel.read(stream)], False
        if opcode == Opcode.MESSAGE:
            return [Message.read(stream, len(body))], False
        if opcode == Opcode.METADATA:
            return [Metadata.read(stream)], False
        if opcode == Opcode.ATTACHMENT:
            return [Attachment.read(stream)], False
        # message indexes, chunk indexes, statistics, summary offsets: not data
        return [], opcode in (Opcode.DATA_END, Opcode.FOOTER)


class _Salvage:
    """One pass over the source, writing the new file as it goes."""

    def __init__(self, inp: io.BufferedReader, out: Any, report: RecoveryReport) -> None:
        self.scan = Scan(inp, report.source_bytes)
        self.report = report
        self.out = out
        self.writer: Writer | None = None
        self.schemas: dict[int, int] = {}  # source schema id -> new id
        self.channels: dict[int, int] = {}  # source channel id -> new id
        self.topics: dict[int, str] = {}

    def run(self) -> None:
        for rec in self.scan:
            if isinstance(rec, Header):
                self._start(rec)
            elif isinstance(rec, Metadata):
                assert self.writer is not None
                self.writer.add_metadata(rec.name, rec.metadata)
                self.report.metadata += 1
            elif isinstance(rec, Attachment):
                assert self.writer is not None
                self.writer.add_attachment(
                    rec.create_time, rec.log_time, rec.name, rec.media_type, rec.data
                )
                self.report.attachments += 1
            else:
                self._copy(rec)
        rep, scan = self.report, self.scan
        rep.salvaged_bytes, rep.complete, rep.stopped = (
            scan.salvaged_bytes,
            scan.complete,
            scan.stopped,
        )
        rep.chunks = scan.chunks
        if self.writer is None:
            msg = f"{self.report.source} has no MCAP header record: nothing to recover"
            raise RecorderError(msg)
        self._finish()

    def _start(self, header: Header) -> None:
        self.writer = Writer(
            self.out, chunk_size=4 * 1024 * 1024, compression=CompressionType.NONE,
            index_types=IndexType.ALL,
        )  # fmt: skip
        self.writer.start(profile=header.profile, library=header.library)

    def _copy(self, rec: Any) -> None:
        assert self.writer is not None
        if isinstance(rec, Message):
            channel = self.channels.get(rec.channel_id)
            if channel is None:
                return  # a message before its channel: cannot be decoded, leave it out
            self.writer.add_message(channel, rec.log_time, rec.data, rec.publish_time, rec.sequence)
            rep = self.report
            if rep.messages == 0 or rec.log_time < rep.first_log_time:
                rep.first_log_time = rec.log_time
            rep.last_log_time = max(rep.last_log_time, rec.log_time)
            rep.messages += 1
            topic = self.topics[rec.channel_id]
            rep.topics[topic] = rep.topics.get(topic, 0) + 1
        elif isinstance(rec, Schema):
            if rec.id not in self.schemas:
                self.schemas[rec.id] = self.writer.register_schema(rec.name, rec.encoding, rec.data)
                self.report.schemas += 1
        elif isinstance(rec, Channel):
            if rec.id not in self.channels:
                schema = self.schemas.get(rec.schema_id, 0) if rec.schema_id else 0
                self.channels[rec.id] = self.writer.register_channel(
                    rec.topic, rec.message_encoding, schema, dict(rec.metadata)
                )
                self.topics[rec.id] = rec.topic
                self.report.channels += 1

    def _finish(self) -> None:
        assert self.writer is not None
        rep = self.report
        self.writer.add_metadata(
            RECOVERY_METADATA,
            metadata_to_mcap(
                {
                    "source": rep.source.name,
                    "source_bytes": rep.source_bytes,
                    "salvaged_bytes": rep.salvaged_bytes,
                    "complete": rep.complete,
                    "stopped": rep.stopped,
                    "messages": rep.messages,
                    "recovered_ns": time.time_ns(),
                }
            ),
        )
        self.writer.finish()


def _name(opcode: int) -> str:
    try:
        return Opcode(opcode).name.lower()
    except ValueError:
        return f"0x{opcode:02x}"
