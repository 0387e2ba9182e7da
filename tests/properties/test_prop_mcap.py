"""Properties of the MCAP integrity checks on arbitrary and mutated bytes: the scan, the
footer and chunk checks never raise anything but their documented errors, and a
recording with any byte changed never reads as good (it does not open, names damage, or
says it is cut).  The mutations start from a real recording of the real writer."""

from __future__ import annotations

import functools
import io
import tempfile
from pathlib import Path

from hypothesis import given
from hypothesis import strategies as st

from recorder.errors import RecorderError
from recorder.read.integrity import ChunkDamaged, check_footer, chunk_records
from recorder.read.reader import open_recording
from recorder.read.scan import MAGIC, Scan
from tests.support.make_recording import make_recording

NAME = "no-disturb-s-kcf.mcap"


@functools.cache
def original() -> bytes:
    with tempfile.TemporaryDirectory() as d:
        path = make_recording(Path(d), "kcf", n=12, name=NAME, chunk_bytes=16 * 1024)
        return path.read_bytes()


def scan_all(data: bytes) -> Scan:
    scan = Scan(io.BytesIO(data), len(data))
    for _ in scan:
        pass
    return scan


@given(st.binary(max_size=600))
def test_the_scan_of_arbitrary_bytes_never_raises(data: bytes) -> None:
    scan_all(data)
    scan_all(MAGIC + data)
    scan_all(original()[:80] + data)


@given(st.binary(max_size=300))
def test_the_footer_and_chunk_checks_raise_only_their_own_errors(data: bytes) -> None:
    fh = io.BytesIO(data)
    start, why = check_footer(fh, len(data))
    assert start == -1 and why or start >= 0

    class Index:
        chunk_length = len(data)
        message_start_time = message_end_time = 0
        uncompressed_size = compressed_size = len(data)
        compression = ""

    try:
        chunk_records(b"\x06" + data, Index())
    except ChunkDamaged as exc:
        assert str(exc)


def read_back(data: bytes) -> str:
    """How the rovlock reader takes ``data`` as a file: "refused" (RecorderError, the
    documented one), "damaged" (damage named after a full check), "cut" (truncated), or
    "good"."""
    with tempfile.TemporaryDirectory() as d:
        path = Path(d) / NAME
        path.write_bytes(data)
        try:
            with open_recording(path) as rec:
                rec.verify()
                for _ in rec.records(skip_damaged=True):
                    pass
                if rec.damage:
                    return "damaged"
                return "cut" if rec.truncated else "good"
        except RecorderError:
            return "refused"


mutation = st.one_of(
    st.tuples(st.just("flip"), st.integers(0, 10**7), st.integers(0, 7)),
    st.tuples(st.just("zero"), st.integers(0, 10**7), st.integers(1, 16)),
    st.tuples(st.just("cut"), st.integers(0, 10**7), st.just(0)),
    st.tuples(st.just("insert"), st.integers(0, 10**7), st.integers(1, 8)),
)


@given(st.lists(mutation, min_size=1, max_size=3))
def test_a_changed_byte_never_reads_as_good(changes: list[tuple[str, int, int]]) -> None:
    good = original()
    data = bytearray(good)
    for kind, at, arg in changes:
        if not data:
            break  # cut to nothing: nothing more to change
        at %= len(data)
        if kind == "flip":
            data[at] ^= 1 << arg
        elif kind == "zero":
            data[at : at + arg] = bytes(len(data[at : at + arg]))
        elif kind == "cut":
            del data[at:]
        else:
            data[at:at] = bytes([0xA5] * arg)
    if bytes(data) == good:
        assert read_back(bytes(data)) == "good"
        return
    assert read_back(bytes(data)) != "good"
