"""Walk an MCAP file as a stream, record by record, never trusting a length it cannot check.

``Scan`` is what reads a file that has no usable summary: a ``.part`` left by a crash,
a file whose footer or summary is damaged.  ``recorder.recover`` and the reader share it.
It yields the records of the data section in file order and never raises for damage:

- a file cut inside a record, a header that is not first: reading *stops* there
  (``stopped`` says why, ``salvaged_bytes`` how far it got); everything before it is
  all there;
- a chunk whose CRC does not match or whose header does not parse, but whose framing
  holds (the next record starts at a valid opcode and fits in the file): the chunk is
  *skipped* and listed in ``damage``; reading goes on after it.  Chunks are all or
  nothing;
- a record whose opcode or length is damaged (a metadata or attachment record whose
  length does not end where the next record starts, an impossible opcode, a length past
  the end): reading goes on at the next chunk whose framing holds and whose CRC matches,
  and the bytes between are listed in ``damage``; only when there is none (a file cut
  inside its last record) does reading stop.

The writer repeats the schemas and channels in every chunk (``recorder.mcap_out``), so
the chunks after a damaged one still say what their messages are.  ``data_crc_mismatch``
is set when the file's ``DataEnd`` CRC does not match the bytes before it.

A length is only used once it is known to fit in the file, so a flipped byte in a
length can never make the reader allocate more than the file holds.
"""

from __future__ import annotations

import io
import struct
import zlib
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
_REPAIR_MAX = 64 << 20  # the largest record read by its fields
_CHUNK_MIN = 8 + 8 + 8 + 4 + 4 + 8  # times, uncompressed size and CRC, two lengths
_CORRUPT = (
    McapError,
    CRCValidationError,
    struct.error,
    UnicodeDecodeError,
    ValueError,
    OverflowError,  # a damaged length too big for an index (found by tests/properties)
    IndexError,
)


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
        #: (DataEnd offset, stored, computed) when the data section's CRC does not match
        self.data_crc_mismatch: tuple[int, int, int] | None = None
        self._data: Any = None

    def __iter__(self) -> Iterator[Any]:
        self.inp.seek(0)
        if self.inp.read(len(MAGIC)) != MAGIC:
            self.stopped = "no MCAP magic at the start"
            return
        offset = self.salvaged_bytes = len(MAGIC)
        crc: int | None = zlib.crc32(MAGIC)  # of the data section so far (DataEnd's CRC)
        while True:
            self.inp.seek(offset)
            head = self.inp.read(9)
            if len(head) < 9:
                why = "the file ends inside a record header" if head else "no data end"
                self._stop(offset, why)
                return
            opcode, length = _RECORD.unpack(head)
            why = ""
            if opcode not in _VALID_OPCODES:
                why = f"invalid record opcode 0x{opcode:02x} at byte {offset}"
            elif offset + 9 + length > self.size:
                why = f"the last record ({_name(opcode)}) is incomplete"
            if why and opcode in (Opcode.METADATA, Opcode.ATTACHMENT):
                repaired = self._repair(offset, opcode, why)
                if repaired is not None:
                    offset, crc = repaired[0], None
                    self.salvaged_bytes = offset
                    yield repaired[1]
                    continue
            if why:
                nxt = self._resync(offset, why, opcode if opcode in _VALID_OPCODES else -1)
                if nxt < 0:
                    self._stop(offset, why)
                    return
                offset, crc = nxt, None
                continue
            body = self.inp.read(length)
            if opcode == Opcode.DATA_END and len(body) >= 4 and crc is not None:
                (stored,) = struct.unpack_from("<I", body, 0)
                if stored and stored != crc:
                    self.data_crc_mismatch = (offset, stored, crc)
            if crc is not None:
                crc = zlib.crc32(body, zlib.crc32(head, crc))
            end = offset + 9 + length
            try:
                records, done = self._records(opcode, body)
                if (
                    opcode in (Opcode.METADATA, Opcode.ATTACHMENT)
                    and not _self_checked(opcode, body)
                    and not self._next_ok(end)
                ):
                    msg = "its length does not end where the next record starts"
                    raise ValueError(msg)
            except _CORRUPT as exc:
                if opcode == Opcode.CHUNK and self._framed(end):
                    self.damage.append(_chunk_damage(self.chunks, offset, body, exc))
                    self.chunks += 1
                    records, done = [], False
                else:
                    why = f"corrupt {_name(opcode)} record at byte {offset}: {exc}"
                    repaired = None
                    if opcode in (Opcode.METADATA, Opcode.ATTACHMENT):
                        repaired = self._repair(offset, opcode, why)
                    if repaired is not None:
                        offset, crc = repaired[0], None
                        self.salvaged_bytes = offset
                        yield repaired[1]
                        continue
                    nxt = self._resync(offset, why, opcode)
                    if nxt < 0:
                        self._stop(offset, why)
                        return
                    offset, crc = nxt, None
                    continue
            offset = end
            self.salvaged_bytes = offset
            yield from records
            if done:
                self.complete = True
                return

    def _resync(self, offset: int, why: str, opcode: int) -> int:
        """After a record at ``offset`` that cannot be read (its opcode or length is
        damaged): the offset of the next chunk whose framing holds and whose CRC matches
        (a chunk's CRC makes a false find all but impossible); the bytes between are
        named as damage.  -1 when there is none (a file cut there: reading stops)."""
        if self.header is None:
            return -1
        data = self._bytes()
        pos: int = data.find(b"\x06", offset + 1)
        while pos >= 0:
            if self._sound_chunk(data, pos):
                what = _name(opcode) if opcode >= 0 else "record"
                what = {"metadata": "metadata", "attachment": "attachment"}.get(what, "data")
                reason = f"{why}; bytes {offset}..{pos} skipped, reading went on at a chunk"
                self.damage.append(Damage(what, offset, 0, 0, reason))
                return pos
            pos = data.find(b"\x06", pos + 1)
        return -1

    def _repair(self, offset: int, opcode: int, why: str) -> tuple[int, Any] | None:
        """A metadata or attachment record whose own length is damaged, read by the
        lengths of its fields: (where the next record starts, the record) when those
        end where a sound record starts and its own check holds (an attachment's CRC, a
        metadata record's checksum: one without, from an older writer, is not trusted);
        else None."""
        from recorder.typestore import CHECKSUM_KEY, checksum_problem

        data = self._bytes()
        body = data[offset + 9 : min(self.size, offset + 9 + _REPAIR_MAX)]
        stream = ReadDataStream(io.BytesIO(body))
        try:
            if opcode == Opcode.ATTACHMENT:
                rec: Any = Attachment.read(stream)
                end = offset + 9 + stream.count
                (crc,) = struct.unpack_from("<I", data, end - 4)
                if not crc or zlib.crc32(data[offset + 9 : end - 4]) != crc:
                    return None
            else:
                rec = Metadata.read(stream)
                end = offset + 9 + stream.count
                if CHECKSUM_KEY not in rec.metadata or checksum_problem(rec.metadata):
                    return None
        except _CORRUPT:
            return None
        if end >= self.size or not self._framed(end):
            return None
        reason = f"{why}; its length is damaged, read by its fields up to byte {end}"
        name = getattr(rec, "name", "")
        self.damage.append(Damage(_name(opcode), offset, 0, 0, reason, name=name))
        return end, rec

    def _bytes(self) -> Any:
        """The whole file as a buffer (memory-mapped when it is a real file)."""
        if self._data is None:
            try:
                import mmap

                self._data = mmap.mmap(self.inp.fileno(), 0, access=mmap.ACCESS_READ)
            except (AttributeError, OSError, ValueError, io.UnsupportedOperation):
                pos = self.inp.tell()
                self.inp.seek(0)
                self._data = self.inp.read()
                self.inp.seek(pos)
        return self._data

    def _sound_chunk(self, data: Any, pos: int) -> bool:
        if pos + 9 + _CHUNK_MIN > self.size:
            return False
        length = struct.unpack_from("<Q", data, pos + 1)[0]
        if length < _CHUNK_MIN or pos + 9 + length > self.size:
            return False
        if not struct.unpack_from("<I", data, pos + 9 + 24)[0]:
            return False  # no CRC: nothing to trust it by
        if not self._framed(pos + 9 + length):
            return False
        try:
            chunk = Chunk.read(ReadDataStream(io.BytesIO(data[pos + 9 : pos + 9 + length])))
            breakup_chunk(chunk, validate_crc=True)
        except _CORRUPT:
            return False
        return True

    def _next_ok(self, nxt: int) -> bool:
        """Whether what follows a record at ``nxt`` could be a record: the file's end,
        a file cut inside the next record's header, or a valid opcode."""
        if nxt + 9 > self.size:
            return nxt <= self.size
        pos = self.inp.tell()
        try:
            self.inp.seek(nxt)
            op = self.inp.read(1)
        finally:
            self.inp.seek(pos)
        return bool(op) and op[0] in _VALID_OPCODES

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


def _self_checked(opcode: int, body: bytes) -> bool:
    """Whether a metadata or attachment record's own check holds over exactly ``body``
    (an attachment's CRC, a metadata record's checksum): then its length is right,
    whatever follows it."""
    from recorder.typestore import CHECKSUM_KEY, checksum_problem

    try:
        if opcode == Opcode.ATTACHMENT:
            (crc,) = struct.unpack_from("<I", body, len(body) - 4)
            return bool(crc) and zlib.crc32(memoryview(body)[:-4]) == crc
        stream = ReadDataStream(io.BytesIO(body))
        rec = Metadata.read(stream)
        if stream.count != len(body):
            return False  # its fields end before its length does: the length is wrong
        return CHECKSUM_KEY in rec.metadata and not checksum_problem(rec.metadata)
    except _CORRUPT:
        return False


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
