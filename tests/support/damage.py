"""Make damaged recordings: flip bytes at the places a real file can be hit.

``spots(path)`` names byte offsets inside a real recording -- a chunk's records, each
field of a chunk header, the summary, the session metadata, the attachment -- from the
file's own indexes; ``flipped(src, dst, offset)`` copies it with that byte inverted.
"""

from __future__ import annotations

from pathlib import Path

from mcap.reader import SeekingReader

from tests.support.make_recording import make_recording

#: a chunk header, byte offsets from the chunk's opcode (see recorder/read/integrity.py)
HEADER_FIELDS = {
    "length": 1 + 5,  # a high byte: a length far past the file
    "start_time": 9,
    "end_time": 17,
    "uncompressed_size": 25 + 6,
    "crc": 33,
    "compression_length": 37 + 3,  # the MemoryError of a raw mcap read
    "records_length": 41 + 5,
}


def make_clean(folder: Path, name: str) -> Path:
    return make_recording(folder, "kcf", n=60, name=name, chunk_bytes=24 * 1024)


def summary(path: Path):
    with open(path, "rb") as f:
        return SeekingReader(f).get_summary()


def chunks(path: Path) -> list:
    return sorted(summary(path).chunk_indexes, key=lambda ci: ci.chunk_start_offset)


def flipped(src: Path, dst: Path, offset: int, mask: int = 0xFF) -> Path:
    data = bytearray(src.read_bytes())
    data[offset] ^= mask
    dst.write_bytes(bytes(data))
    return dst


def spots(path: Path) -> dict[str, int]:
    """Damage name -> the byte offset to flip, in ``path``."""
    s = summary(path)
    cis = chunks(path)
    mid = cis[len(cis) // 2]
    out = {"records": mid.chunk_start_offset + mid.chunk_length - 100}
    out.update({f"header_{k}": mid.chunk_start_offset + v for k, v in HEADER_FIELDS.items()})
    footer_at = path.stat().st_size - 8 - 29
    start = next(iter(s.chunk_indexes)) and None
    with open(path, "rb") as f:
        f.seek(footer_at + 9)
        start = int.from_bytes(f.read(8), "little")
    out["summary"] = start + (footer_at - start) // 2
    meta = next(m for m in s.metadata_indexes if m.name == "rovlock.session")
    out["session_metadata"] = meta.offset + meta.length // 2
    att = s.attachment_indexes[0]
    out["attachment"] = att.offset + att.length - 10
    return out


def chunk_keys(path: Path, ci) -> set[tuple[int, int, bytes]]:
    """(log time, sequence, data) of the messages in one chunk of a clean file."""
    from mcap.data_stream import ReadDataStream
    from mcap.records import Chunk, Message
    from mcap.stream_reader import breakup_chunk

    with open(path, "rb") as f:
        f.seek(ci.chunk_start_offset + 9)
        records = breakup_chunk(Chunk.read(ReadDataStream(f)), validate_crc=True)
    return {(m.log_time, m.sequence, bytes(m.data)) for m in records if isinstance(m, Message)}


def mid_chunk(path: Path) -> int:
    """The number of the chunk ``spots`` damages (the middle one)."""
    return len(chunks(path)) // 2


def bad_cdr(src: Path, dst: Path, topic: str) -> Path:
    """A copy whose first ``topic`` message has a CDR string length far past its end, with
    the chunk's CRC made right again: bytes a CRC cannot catch (a writer's bug, a foreign
    tool) must still not decode into a wrong record."""
    import struct
    import zlib

    from recorder.read.reader import open_recording

    with open_recording(src) as rec:
        m = next(rec.raw([topic]))
    data = bytearray(src.read_bytes())
    raw = bytes(data)
    ci = next(
        c
        for c in chunks(src)  # the chunk that holds it (chunks may touch in time)
        if raw.find(m.data, c.chunk_start_offset, c.chunk_start_offset + c.chunk_length) > 0
    )
    start, end = ci.chunk_start_offset, ci.chunk_start_offset + ci.chunk_length
    at = raw.find(m.data, start, end)
    data[at + 4 + 8 : at + 4 + 12] = struct.pack("<I", 0x7FFFFFFF)  # the frame_id length
    records = start + 9 + 8 * 3 + 4 + 4 + 8  # chunk head, empty compression, records length
    data[start + 33 : start + 37] = struct.pack("<I", zlib.crc32(bytes(data[records:end])))
    # and the data section's CRC too (DataEnd, right before the summary)
    (summary,) = struct.unpack_from("<Q", data, len(data) - 8 - 20 - 9 + 9)
    data_end = summary - 13
    assert data[data_end] == 0x0F
    data[data_end + 9 : data_end + 13] = struct.pack("<I", zlib.crc32(bytes(data[:data_end])))
    dst.write_bytes(bytes(data))
    return dst
