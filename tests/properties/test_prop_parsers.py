"""Properties of the small parsers of outside text and bytes: H.264 Annex B splitting,
SDP, and the acquisition-name grammar (round trip, and the schema's own regex)."""

from __future__ import annotations

import base64
import re
from pathlib import Path

import pytest
from hypothesis import given
from hypothesis import strategies as st

from lockctl.errors import LockctlError
from lockctl.video.sources import parse_sdp
from recorder.errors import RecorderError
from recorder.h264 import is_keyframe as h264_keyframe
from recorder.h264 import split_annexb
from recorder.naming import DISTURBANCES, AcquisitionName, format_name, parse_name

ROOT = Path(__file__).resolve().parents[2]

# a NAL unit as an encoder writes it: emulation prevention leaves no 00 00 0x (x <= 3)
# inside, and it does not end in a zero byte
nal = (
    st.binary(min_size=1, max_size=60)
    .map(lambda b: b.replace(b"\x00\x00", b"\x00\x03\x00"))
    .filter(lambda b: b[-1] != 0 and b[0] != 0)
)


@given(st.lists(nal, max_size=12), st.lists(st.booleans(), max_size=12))
def test_annex_b_split_gives_back_the_nal_units(nals: list[bytes], long: list[bool]) -> None:
    codes = [
        b"\x00\x00\x00\x01" if i < len(long) and long[i] else b"\x00\x00\x01"
        for i in range(len(nals))
    ]
    data = b"".join(c + n for c, n in zip(codes, nals, strict=True))
    assert split_annexb(data) == nals
    assert h264_keyframe(data) == any(n[0] & 0x1F == 5 for n in nals)


@given(st.binary(max_size=300))
def test_annex_b_split_of_any_bytes_never_raises_and_gives_no_start_code(data: bytes) -> None:
    parts = split_annexb(data)
    assert all(parts) and all(b"\x00\x00\x01" not in p for p in parts)
    assert sum(len(p) for p in parts) <= len(data)
    h264_keyframe(data)


@given(st.text(max_size=400))
def test_parse_sdp_of_any_text_is_a_checked_answer_or_one_error(text: str) -> None:
    try:
        port, pt, sprop = parse_sdp(text)
    except LockctlError as exc:
        assert str(exc) and "\n" not in str(exc)
        return
    assert 1 <= port <= 65535 and pt is not None and 0 <= pt <= 127
    assert isinstance(sprop, bytes)


@given(
    st.integers(0, 200_000),
    st.integers(0, 300),
    st.lists(st.binary(min_size=1, max_size=30), max_size=3),
    st.sampled_from(["\r\n", "\n"]),
)
def test_parse_sdp_round_trip(port: int, pt: int, sets: list[bytes], eol: str) -> None:
    sprop = ",".join(base64.b64encode(s).decode() for s in sets)
    lines = ["v=0", "o=- 0 0 IN IP4 127.0.0.1", "s=cam", f"m=video {port} RTP/AVP {pt}"]
    if sets:
        lines.append(f"a=fmtp:{pt} packetization-mode=1;sprop-parameter-sets={sprop}")
    text = eol.join(lines) + eol
    if not (1 <= port <= 65535 and pt <= 127):
        with pytest.raises(LockctlError, match="must be within"):
            parse_sdp(text)
        return
    got_port, got_pt, got_sprop = parse_sdp(text)
    assert (got_port, got_pt) == (port, pt)
    assert got_sprop == b"".join(b"\x00\x00\x00\x01" + s for s in sets)


code = st.from_regex(r"[a-z0-9]{1,32}", fullmatch=True)
tracker = st.from_regex(r"[a-z][a-z0-9]{0,31}", fullmatch=True)


@given(st.sampled_from(DISTURBANCES), code, tracker, st.integers(1, 10**6), st.booleans())
def test_acquisition_names_round_trip(d: str, o: str, t: str, r: int, part: bool) -> None:
    name = format_name(d, o, t, r)
    acq = parse_name(name + (".part" if part else ""))
    assert (acq.disturbance, acq.object, acq.tracker, acq.repeat) == (d, o, t, r)
    assert acq.filename == name and AcquisitionName(d, o, t, r).filename == name


@given(
    st.one_of(
        st.text(max_size=80),
        st.from_regex(
            r"(no|with|bubble)-disturb-[a-z0-9-]{1,40}(-r[0-9]{1,4})?\.mcap", fullmatch=True
        ),
    )
)
def test_any_text_parses_to_a_name_that_formats_back_or_is_one_error(text: str) -> None:
    regex = re.compile((ROOT / "schema" / "acquisition-name.regex").read_text().strip())
    try:
        acq = parse_name(text)
    except RecorderError as exc:
        assert str(exc) and "\n" not in str(exc)
        assert "/" in text or not regex.fullmatch(text)
        return
    last = text.rsplit("/", 1)[-1].removesuffix(".part")
    assert acq.filename == last and regex.fullmatch(last)
