"""Walk an MCAP file as a stream, record by record, never trusting a length it cannot check.

``Scan`` is what reads a file that has no usable summary: a ``.part`` left by a crash,
a file whose footer or summary is damaged.  ``recorder.recover`` and the reader share it.
It yields the records of the data section in file order and never raises for damage:

- a record that runs past the end of the file, an impossible opcode, a header that is
  not first: reading *stops* there (``stopped`` says why, ``salvaged_bytes`` how far it
  got); everything before it is all there;
- a chunk whose CRC does not match or whose header does not parse, but whose framing
  holds (the next record starts at a valid opcode and fits in the file): the chunk is
  *skipped* and listed in ``damage``; reading goes on after it.  Chunks are all or
  nothing.

A length is only used once it is known to fit in the file, so a flipped byte in a
length can never make the reader allocate more than the file holds.
"""

from __future__ import annotations

import io
import struct
from collections.abc import Iterator
from typing import Any

from mcap.data_stream import ReadDataStream
from mcap.exceptions import McapError
from mcap.opcode import Opcode
from mcap.records import Attachment, Channel, Chunk, Header, Message, Metadata, Schema
from mcap.stream_reader import CRCValidationError, breakup_chunk

from recorder.read.integrity import Damage

MAGIC = b"\x89MCAP0\r\n"
_VALID_OPCODES = {int(op) for op in Opcode} - {0}
_RECORD = struct.Struct("<BQ")
_CORRUPT = (McapError, CRCValidationError, struct.error, UnicodeDecodeError, ValueError)


class Scan:
    """Iterate the records of a possibly truncated or damaged MCAP file (see the module
    docstring): ``Header``, ``Schema``, ``Channel``, ``Message`` (also those inside
    chunks), ``Metadata``, ``Attachment``."""

    def __init__(self, inp: Any, size: int) -> None:
        self.inp = inp
        self.size = size
        self.salvaged_bytes = 0
        self.complete = False
        self.stopped = ""
        self.chunks = 0
        self.header: Header | None = None
        self.damage: list[Damage] = []

    def __iter__(self) -> Iterator[Any]:
        self.inp.seek(0)
        if self.inp.read(len(MAGIC)) != MAGIC:
            self.stopped = "no MCAP magic at the start"
            return
        offset = self.salvaged_bytes = len(MAGIC)
        while True:
            head = self.inp.read(9)
            if len(head) < 9:
                why = "the file ends inside a record header" if head else "no data end"
                self._stop(offset, why)
                return
            opcode, length = _RECORD.unpack(head)
            if opcode not in _VALID_OPCODES:
                self._stop(offset, f"invalid record opcode 0x{opcode:02x} at byte {offset}")
                return
            if offset + 9 + length > self.size:
                self._stop(offset, f"the last record ({_name(opcode)}) is incomplete")
                return
            body = self.inp.read(length)
            try:
                records, done = self._records(opcode, body)
            except _CORRUPT as exc:
                if not (opcode == Opcode.CHUNK and self._framed(offset + 9 + length)):
                    self._stop(offset, f"corrupt {_name(opcode)} record at byte {offset}: {exc}")
                    return
                self.damage.append(_chunk_damage(self.chunks, offset, body, exc))
                self.chunks += 1
                records, done = [], False
            offset += 9 + length
            self.salvaged_bytes = offset
            yield from records
            if done:
                self.complete = True
                return

    def _framed(self, nxt: int) -> bool:
        """Whether a valid record starts at ``nxt`` (or the file ends there): then the
        damaged record's own length was right and reading can go on after it."""
        if nxt == self.size:
            return True
        pos = self.inp.tell()
        try:
            self.inp.seek(nxt)
            head = self.inp.read(9)
        finally:
            self.inp.seek(pos)
        if len(head) < 9:
            return False
        opcode, length = _RECORD.unpack(head)
        return opcode in _VALID_OPCODES and nxt + 9 + length <= self.size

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


def _chunk_damage(index: int, offset: int, body: bytes, exc: BaseException) -> Damage:
    """A skipped chunk; its log-time range from its own header (best effort: the header
    may be what is damaged)."""
    start = end = 0
    if len(body) >= 16:
        start, end = struct.unpack_from("<QQ", body, 0)
        if end < start:
            start = end = 0
    reason = "CRC mismatch" if isinstance(exc, CRCValidationError) else f"corrupt ({exc})"
    return Damage("chunk", offset, start, end, reason, chunk=index)


def _name(opcode: int) -> str:
    try:
        return Opcode(opcode).name.lower()
    except ValueError:
        return f"0x{opcode:02x}"
