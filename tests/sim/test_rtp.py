"""The simulator's H.264 RTP stream, received over real UDP by the engine's depacketiser and by
PyAV/FFmpeg through the SDP the simulator prints."""

from __future__ import annotations

import socket
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from lockctl.errors import LockctlError
from lockctl.sim.rtp import PAYLOAD_TYPE, H264Encoder, RtpPacketizer, RtpStreamer, parse_video_url
from lockctl.video.sources import RtpH264Source, parse_sdp
from recorder.h264 import NAL_FU_A, split_annexb

W, H = 320, 240


def free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def frame(i: int) -> np.ndarray:
    """A moving white square on a grey ramp: enough texture to give P-frames some work."""
    img = np.tile(np.linspace(30, 200, W, dtype=np.uint8)[None, :, None], (H, 1, 3))
    img[60:120, 40 + 3 * i : 100 + 3 * i] = 255
    return img


def test_split_annexb_handles_3_and_4_byte_start_codes() -> None:
    data = b"\x00\x00\x00\x01\x67AB\x00\x00\x01\x68C\x00\x00\x00\x01\x65DEF"
    assert split_annexb(data) == [b"\x67AB", b"\x68C", b"\x65DEF"]


def test_packetizer_fragments_large_nals_and_marks_the_last_packet() -> None:
    nal = bytes([0x65]) + bytes(range(256)) * 20  # 5121 bytes: FU-A
    pk = RtpPacketizer(ssrc=0x1234, seq0=65534, ts0=10, mtu=1000)
    packets = pk.packetize(b"\x00\x00\x00\x01\x67\x01\x02" + b"\x00\x00\x00\x01" + nal, 10**9)
    assert packets[0][12:] == b"\x67\x01\x02"  # single NAL unit packet
    fus = packets[1:]
    assert all(p[12] & 0x1F == NAL_FU_A for p in fus)
    assert fus[0][13] & 0x80 and fus[-1][13] & 0x40  # start and end bits
    assert b"".join(p[14:] for p in fus) == nal[1:]
    assert [p[1] >> 7 for p in packets] == [0] * (len(packets) - 1) + [1]
    assert {p[1] & 0x7F for p in packets} == {PAYLOAD_TYPE}
    seqs = [int.from_bytes(p[2:4], "big") for p in packets]
    assert seqs[:3] == [65534, 65535, 0]  # wraps
    assert {int.from_bytes(p[4:8], "big") for p in packets} == {10 + 90_000}
    assert max(len(p) for p in packets) <= 12 + 1000


def test_encoder_keyframes_carry_sps_pps() -> None:
    enc = H264Encoder(W, H, 10.0)  # keyint 1 s = 10 frames
    units = [u for i in range(21) for u in enc.encode(frame(i), i * 100_000_000)]
    assert len(units) == 21  # zerolatency: one access unit per frame, at once
    keys = [u.seq for u in units if u.keyframe]
    assert keys == [0, 10, 20]
    for u in units:
        types = {n[0] & 0x1F for n in split_annexb(u.data)}
        assert (7 in types and 8 in types and 5 in types) == u.keyframe
    with pytest.raises(LockctlError, match="even"):
        H264Encoder(321, 240, 30.0)


def test_engine_depacketiser_decodes_every_frame() -> None:
    port = free_port()
    streamer = RtpStreamer(f"udp://127.0.0.1:{port}", W, H, 30.0, seed=3)
    p, pt, sprop = parse_sdp(streamer.sdp())
    assert (p, pt) == (port, 96) and sprop
    src = RtpH264Source(port, host="127.0.0.1", payload_type=pt, sprop=sprop)
    src.open()
    got = []
    try:
        for i in range(40):
            streamer.send_frame(frame(i), i * 33_333_333)
            while (vf := src.read(0.2 if len(got) < i + 1 else 0.0)) is not None:
                got.append(vf)
    finally:
        src.close()
        streamer.close()
    assert len(got) == 40 and src.lost_packets == 0
    assert all(g.frame_bgr is not None and (g.width, g.height) == (W, H) for g in got)
    # the decode is the picture that was sent (H.264 at these settings: a few grey levels off)
    err = np.abs(got[-1].frame_bgr.astype(int) - frame(39).astype(int)).mean()
    assert err < 6.0, err
    # 90 kHz timestamps follow the frame stamps
    assert (got[1].rtp_ts - got[0].rtp_ts) % 2**32 == 3000
    assert streamer.frames == 40 and streamer.packets >= 40


def test_pyav_decodes_the_stream_through_the_sdp(tmp_path: Path) -> None:
    import av

    port = free_port()
    streamer = RtpStreamer(f"udp://127.0.0.1:{port}", W, H, 30.0)
    sdp = tmp_path / "sim.sdp"
    sdp.write_text(streamer.sdp())
    result: dict[str, object] = {"sizes": []}

    def receive() -> None:
        try:
            with av.open(
                str(sdp), format="sdp", timeout=5.0, options={"protocol_whitelist": "file,udp,rtp"}
            ) as c:
                for fr in c.decode(video=0):
                    result["sizes"].append((fr.width, fr.height))  # type: ignore[union-attr]
                    if len(result["sizes"]) >= 10:  # type: ignore[arg-type]
                        return
        except Exception as exc:  # noqa: BLE001 - reported by the assertion below
            result["error"] = exc

    rx = threading.Thread(target=receive, daemon=True)
    rx.start()
    i, deadline = 0, time.monotonic() + 10.0
    try:
        while rx.is_alive() and time.monotonic() < deadline:
            streamer.send_frame(frame(i % 60), i * 33_333_333)
            i += 1
            rx.join(1 / 30)  # paced like a camera; ends as soon as the receiver has enough
    finally:
        streamer.close()
    assert "error" not in result, result.get("error")
    assert result["sizes"] == [(W, H)] * 10


@pytest.mark.parametrize(
    "url",
    [
        "rtp://127.0.0.1:5600",
        "udp://127.0.0.1",
        "udp://:5600",
        "udp://127.0.0.1:0",
        "udp://127.0.0.1:70000",
        "5600",
    ],
)
def test_bad_video_url_is_one_clear_error(url: str) -> None:
    with pytest.raises(LockctlError, match="bad video URL"):
        parse_video_url(url)
