"""What is damaged in a recording, found with the checks MCAP itself carries.

MCAP protects a recording with CRC-32s: every chunk has the CRC of its uncompressed
records, the footer the CRC of the summary section (the chunk, metadata and attachment
indexes, the statistics), every attachment the CRC of its fields.  The reader checks
them where it reads (``recorder.read.reader``): a chunk when it is parsed, the summary and the
attachments when the file is opened.  A chunk's header has no CRC of its own, so it is
compared with the chunk's index in the (CRC-checked) summary: times, sizes, compression
and lengths must all agree.  Metadata records have no CRC in MCAP: the writer stores a
checksum of each of its records inside it (``rovlock.crc32``, ``recorder.typestore``),
checked where the record is read, and (older files) every value must be JSON.  The
writer also writes MCAP's data-section CRC (``DataEnd``, over every byte before it): a
change the other checks cannot place (a message index, a record between the chunks) is
damage of the ``data section``.

Every length read from the file is checked against what holds it before it is used, so a
flipped byte cannot make the reader allocate gigabytes (the ``MemoryError`` of a raw
``mcap`` read of a damaged chunk header).

``Damage`` is one damaged part: what, where, which log-time range it held, why.
"""

from __future__ import annotations

import struct
import zlib
from typing import Any, NamedTuple

#: opcode, length, message start and end time, uncompressed size and crc, compression length
CHUNK_HEAD = struct.Struct("<BQQQQII")
_FOOTER = struct.Struct("<BQQQI")  # opcode, length, summary start, summary offset start, crc
FOOTER_BYTES = _FOOTER.size + 8  # the footer record and the closing magic
_OP_CHUNK, _OP_FOOTER, _OP_ATTACHMENT, _OP_METADATA = 0x06, 0x02, 0x09, 0x0C
#: check chunk CRCs; only perf/perf_crc.py turns it off, to measure what checking costs
CHECK_CRC = True


class Damage(NamedTuple):
    """One damaged part of a recording."""

    what: str  # "chunk", "summary", "metadata", "attachment", "message"
    offset: int  # byte offset of the damaged record (-1: not known)
    start_ns: int  # the log-time range it held (0, 0: not known)
    end_ns: int
    reason: str
    chunk: int = -1  # chunk number in file order
    name: str = ""  # metadata or attachment name, a message's topic

    def describe(self, t0: int = 0) -> str:
        """One line, times in seconds from ``t0`` (the recording's first message)."""
        where = {
            "chunk": f"chunk {self.chunk}",
            "summary": "summary section",
            "data": "data section",
        }.get(self.what, f"{self.what} {self.name}".strip())
        if self.offset >= 0:
            where += f" at byte {self.offset}"
        if self.start_ns or self.end_ns:
            a, b = ((t - t0) / 1e9 for t in (self.start_ns, self.end_ns))
            where += (
                f" (log time {a:.3f}..{b:.3f} s)"
                if t0
                else f" (log time {self.start_ns}..{self.end_ns} ns)"
            )
        return f"{where}: {self.reason}"

    def to_dict(self, t0: int = 0) -> dict[str, Any]:
        out: dict[str, Any] = dict(self._asdict())
        if t0 and (self.start_ns or self.end_ns):
            out["start_s"] = round((self.start_ns - t0) / 1e9, 3)
            out["end_s"] = round((self.end_ns - t0) / 1e9, 3)
        out["text"] = self.describe(t0)
        return out


class ChunkDamaged(Exception):
    """A chunk failed a check (internal: the reader turns it into a ``Damage``)."""


def chunk_records(raw: bytes, ci: Any) -> tuple[bytes, int, int]:
    """The uncompressed records of one chunk record ``raw`` (opcode included), checked
    against its chunk index ``ci`` and its CRC: (buffer, start, length) of the records
    inside ``buffer``.  ``ChunkDamaged`` with the reason when a check fails."""
    if len(raw) != ci.chunk_length or len(raw) < CHUNK_HEAD.size + 8:
        msg = f"the file ends inside the chunk ({len(raw)} of {ci.chunk_length} bytes)"
        raise ChunkDamaged(msg)
    op, length, start, end, usize, crc, clen = CHUNK_HEAD.unpack_from(raw, 0)
    if op != _OP_CHUNK:
        msg = f"no chunk record where the index says (opcode 0x{op:02x})"
        raise ChunkDamaged(msg)
    if length != len(raw) - 9:
        msg = f"header: record length {length} is not the indexed {len(raw) - 9}"
        raise ChunkDamaged(msg)
    if (start, end) != (ci.message_start_time, ci.message_end_time):
        msg = f"header: log times {start}..{end} are not the indexed ones"
        raise ChunkDamaged(msg)
    if usize != ci.uncompressed_size:
        msg = f"header: uncompressed size {usize} is not the indexed {ci.uncompressed_size}"
        raise ChunkDamaged(msg)
    pos = CHUNK_HEAD.size
    if clen > len(raw) - pos - 8:
        msg = f"header: compression name length {clen} runs past the chunk"
        raise ChunkDamaged(msg)
    compression = raw[pos : pos + clen]
    if compression != ci.compression.encode():
        msg = f"header: compression {compression!r} is not the indexed {ci.compression!r}"
        raise ChunkDamaged(msg)
    pos += clen
    (rlen,) = struct.unpack_from("<Q", raw, pos)
    pos += 8
    if pos + rlen != len(raw) or rlen != ci.compressed_size:
        msg = f"header: records length {rlen} does not fill the chunk"
        raise ChunkDamaged(msg)
    buf, start_at = raw, pos
    if clen:
        buf, start_at = _decompress(ci.compression, raw[pos:], usize), 0
    if len(buf) - start_at != usize:
        msg = f"records: {len(buf) - start_at} bytes, the header says {usize}"
        raise ChunkDamaged(msg)
    if crc and CHECK_CRC:
        got = zlib.crc32(memoryview(buf)[start_at:])
        if got != crc:
            msg = f"CRC mismatch (stored 0x{crc:08x}, computed 0x{got:08x})"
            raise ChunkDamaged(msg)
    return buf, start_at, usize


def _decompress(compression: str, data: bytes, size: int) -> bytes:
    try:
        if compression == "zstd":
            import zstandard

            return bytes(zstandard.decompress(data, max_output_size=size))
        if compression == "lz4":
            import lz4.frame

            return bytes(lz4.frame.decompress(data))
    except ImportError:
        msg = f"compression {compression} is not installed (pip install mcap[{compression}])"
        raise ChunkDamaged(msg) from None
    except Exception as exc:  # noqa: BLE001 - any decompression failure is damage
        msg = f"{compression} data does not decompress ({exc})"
        raise ChunkDamaged(msg) from None
    msg = f"unknown compression {compression!r}"
    raise ChunkDamaged(msg)


def check_footer(fh: Any, size: int) -> tuple[int, str]:
    """(summary start, "") when the footer and the summary it points to are sound;
    (0, "") when the file has no summary; (-1, reason) when they are damaged."""
    if size < 8 + FOOTER_BYTES:
        return -1, "the file is too short for a footer"
    fh.seek(size - FOOTER_BYTES)
    tail = fh.read(FOOTER_BYTES)
    if tail[-8:] != b"\x89MCAP0\r\n":
        return -1, "no MCAP magic at the end (an unfinished or cut file)"
    op, length, start, offsets, crc = _FOOTER.unpack_from(tail, 0)
    footer_at = size - FOOTER_BYTES
    if op != _OP_FOOTER or length != 20:
        return -1, "the footer record is damaged"
    if start == 0:
        return 0, ""
    if not 8 <= start < footer_at or not (offsets == 0 or start <= offsets <= footer_at):
        return -1, f"the footer points outside the file (summary at byte {start})"
    if crc:
        fh.seek(start)
        got = zlib.crc32(fh.read(footer_at - start))
        got = zlib.crc32(tail[: _FOOTER.size - 4], got)
        if got != crc:
            return -1, f"CRC mismatch (stored 0x{crc:08x}, computed 0x{got:08x})"
    return start, ""


_DATA_END = struct.Struct("<BQI")  # opcode 0x0F, length 4, data section CRC


def data_section_crc(fh: Any, summary_start: int) -> tuple[int, int, int]:
    """(offset of the DataEnd record, stored CRC, computed CRC) of a finished file whose
    summary starts at ``summary_start``; stored 0: the writer wrote none (mcap's
    default), not checked; offset -1: no DataEnd record right before the summary."""
    at = summary_start - _DATA_END.size
    if at < 8:
        return -1, 0, 0
    fh.seek(at)
    op, length, stored = _DATA_END.unpack(fh.read(_DATA_END.size))
    if op != 0x0F or length != 4:
        return -1, 0, 0
    if not stored or not CHECK_CRC:
        return at, stored, stored
    fh.seek(0)
    got, left = 0, at
    while left > 0:
        block = fh.read(min(left, 1 << 20))
        if not block:
            break
        got = zlib.crc32(block, got)
        left -= len(block)
    return at, stored, got


def read_indexed(fh: Any, size: int, offset: int, length: int, opcode: int) -> bytes:
    """The bytes of a record an index points to (opcode and length included), checked
    to be that record and to fit; ``ChunkDamaged`` otherwise."""
    if offset < 8 or length < 9 or offset + length > size:
        msg = f"its index points outside the file (byte {offset}, {length} bytes)"
        raise ChunkDamaged(msg)
    fh.seek(offset)
    raw = fh.read(length)
    op, rlen = struct.unpack_from("<BQ", raw, 0)
    if op != opcode or rlen != length - 9:
        msg = f"the record at byte {offset} is not the indexed one (opcode 0x{op:02x}, {rlen})"
        raise ChunkDamaged(msg)
    return bytes(raw)


def check_attachment(raw: bytes) -> None:
    """An attachment record's own CRC (of its fields before the CRC; 0: none written)."""
    (crc,) = struct.unpack_from("<I", raw, len(raw) - 4)
    if crc:
        got = zlib.crc32(memoryview(raw)[9:-4])
        if got != crc:
            msg = f"CRC mismatch (stored 0x{crc:08x}, computed 0x{got:08x})"
            raise ChunkDamaged(msg)
