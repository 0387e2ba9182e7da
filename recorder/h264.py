"""H.264 Annex B helpers: the one parser of the NAL units of an access unit, for the
recorder's frame formats (a keyframe), the live video input, the simulator's streamer and
the exports.  In the bottom layer, below all of them (the layering contract in
pyproject.toml)."""

from __future__ import annotations

NAL_SPS, NAL_PPS, NAL_IDR, NAL_FU_A = 7, 8, 5, 28
START_CODE = b"\x00\x00\x00\x01"


def split_annexb(data: bytes) -> list[bytes]:
    """NAL units of an Annex B byte stream, start codes removed."""
    nals: list[bytes] = []
    i, n = 0, len(data)
    starts: list[int] = []
    while i < n - 2:
        if data[i] == 0 and data[i + 1] == 0 and data[i + 2] == 1:
            starts.append(i + 3)
            i += 3
        else:
            i += 1
    for k, s in enumerate(starts):
        end = starts[k + 1] - 3 if k + 1 < len(starts) else n
        while end > s and data[end - 1] == 0 and k + 1 < len(starts):
            end -= 1  # the zero byte of a 4-byte start code belongs to the next NAL
        if end > s:
            nals.append(data[s:end])
    return nals


def nal_types(data: bytes) -> set[int]:
    """The NAL unit types of an Annex B access unit."""
    return {n[0] & 0x1F for n in split_annexb(data) if n}


def parameter_sets(data: bytes) -> bytes:
    """The SPS and PPS of an Annex B access unit, with start codes (empty if none)."""
    return b"".join(START_CODE + n for n in split_annexb(data) if n[0] & 0x1F in (NAL_SPS, NAL_PPS))


def is_keyframe(data: bytes) -> bool:
    """Whether an Annex B access unit holds an IDR slice (a decoder can start there)."""
    return NAL_IDR in nal_types(data)
