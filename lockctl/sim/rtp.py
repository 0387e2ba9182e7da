"""H.264 over RTP (payload 96) like a BlueOS camera: encoder, RFC 6184 packetiser, SDP.

The encoder is PyAV's libx264 (ultrafast, zerolatency: no B-frames, one packet per frame out
at once), constrained baseline, an IDR every ``keyint_s`` (1 s) with SPS/PPS repeated in front
of each, so a receiver that joins late decodes within a second.  Its output is Annex B access
units, one per frame; they are exposed (``on_access_unit``) because the recorder keeps packets
exactly as a receiver gets them.

The packetiser is ours (not FFmpeg's rtp muxer) so the sequence numbers, timestamps, SSRC and
the marker bit are under our control and the socket errors are ours to report: one NAL per
packet when it fits in ``mtu``, FU-A fragments otherwise, marker on the last packet of a frame,
90 kHz timestamps from the frame stamp.

A receiver opens the SDP text (``sdp()``) with PyAV:
``av.open("stream.sdp", format="sdp", options={"protocol_whitelist": "file,udp,rtp"})``.
"""

from __future__ import annotations

import base64
import errno
import random
import socket
from collections.abc import Callable
from fractions import Fraction
from typing import NamedTuple

import numpy as np

from lockctl.errors import LockctlError
from recorder.h264 import NAL_FU_A, NAL_PPS, NAL_SPS, split_annexb

PAYLOAD_TYPE = 96
CLOCK_HZ = 90_000


class AccessUnit(NamedTuple):
    """One encoded frame, Annex B (start codes included), as sent."""

    seq: int  # frame number from 0
    stamp_ns: int
    data: bytes
    keyframe: bool


def parse_video_url(url: str) -> tuple[str, int]:
    """``udp://HOST:PORT`` -> (host, port)."""
    scheme, _, rest = url.partition("://")
    host, _, port_text = rest.rpartition(":")
    if scheme != "udp" or not host or not port_text.isdigit() or not 0 < int(port_text) < 65536:
        msg = f"bad video URL {url!r}: use udp://HOST:PORT"
        raise LockctlError(msg)
    return host, int(port_text)


class H264Encoder:
    """BGR frames in, Annex B access units out (libx264 through PyAV)."""

    def __init__(self, width: int, height: int, fps: float, *, keyint_s: float = 1.0) -> None:
        if width % 2 or height % 2 or width <= 0 or height <= 0:
            msg = f"H.264 needs an even frame size, not {width}x{height}"
            raise LockctlError(msg)
        self.width, self.height, self.fps = width, height, fps
        self.keyint = max(1, round(fps * keyint_s))
        self._ctx = self._open()
        self._count = 0
        self.sps, self.pps = self._probe_parameter_sets()

    def _open(self):  # type: ignore[no-untyped-def]
        import av

        ctx = av.CodecContext.create("libx264", "w")
        ctx.width, ctx.height, ctx.pix_fmt = self.width, self.height, "yuv420p"
        ctx.time_base = Fraction(1, CLOCK_HZ)
        ctx.framerate = Fraction(self.fps).limit_denominator(1001)
        ctx.options = {
            "preset": "ultrafast",
            "tune": "zerolatency",
            "profile": "baseline",
            # fixed GOP, no scene cuts (predictable keyframes), SPS/PPS before every IDR
            "x264-params": (
                f"keyint={self.keyint}:min-keyint={self.keyint}:scenecut=0:"
                "repeat-headers=1:bframes=0:threads=1"
            ),
        }
        ctx.open()
        return ctx

    def _probe_parameter_sets(self) -> tuple[bytes, bytes]:
        """SPS/PPS for the SDP, from a throwaway encoder with the same settings."""
        probe = self._open()
        try:
            data = b"".join(
                bytes(p)
                for p in self._encode_with(
                    probe, np.zeros((self.height, self.width, 3), np.uint8), 0
                )
            )
            data += b"".join(bytes(p) for p in probe.encode(None))
        finally:
            del probe
        nals = split_annexb(data)
        sps = next((n for n in nals if n[0] & 0x1F == NAL_SPS), b"")
        pps = next((n for n in nals if n[0] & 0x1F == NAL_PPS), b"")
        if not sps or not pps:
            msg = "libx264 gave no SPS/PPS; is PyAV built with libx264?"
            raise LockctlError(msg)
        return sps, pps

    @staticmethod
    def _encode_with(ctx, frame_bgr: np.ndarray, pts: int):  # type: ignore[no-untyped-def]
        import av

        frame = av.VideoFrame.from_ndarray(np.ascontiguousarray(frame_bgr), format="bgr24")
        frame = frame.reformat(format="yuv420p")
        frame.pts = pts
        return ctx.encode(frame)

    def encode(self, frame_bgr: np.ndarray, stamp_ns: int) -> list[AccessUnit]:
        if frame_bgr.shape[:2] != (self.height, self.width):
            got = f"{frame_bgr.shape[1]}x{frame_bgr.shape[0]}"
            msg = f"frame is {got}, the encoder {self.width}x{self.height}"
            raise LockctlError(msg)
        pts = round(self._count * CLOCK_HZ / self.fps)
        self._count += 1
        return [
            AccessUnit(self._count - 1, stamp_ns, bytes(p), bool(p.is_keyframe))
            for p in self._encode_with(self._ctx, frame_bgr, pts)
        ]


class RtpPacketizer:
    """RFC 6184 packetisation (single NAL unit and FU-A), non-interleaved mode."""

    def __init__(self, *, ssrc: int, seq0: int = 0, ts0: int = 0, mtu: int = 1400) -> None:
        self.ssrc, self.seq, self.ts0, self.mtu = ssrc & 0xFFFFFFFF, seq0 & 0xFFFF, ts0, mtu

    def _header(self, marker: bool, ts: int) -> bytes:
        b1 = (0x80 if marker else 0) | PAYLOAD_TYPE
        hdr = bytes([0x80, b1]) + self.seq.to_bytes(2, "big")
        hdr += (ts & 0xFFFFFFFF).to_bytes(4, "big") + self.ssrc.to_bytes(4, "big")
        self.seq = (self.seq + 1) & 0xFFFF
        return hdr

    def timestamp(self, stamp_ns: int) -> int:
        """The RTP timestamp (90 kHz, rounded, 32-bit) that a frame stamped ``stamp_ns`` gets."""
        return (self.ts0 + (stamp_ns * CLOCK_HZ + 500_000_000) // 1_000_000_000) & 0xFFFFFFFF

    def packetize(self, access_unit: bytes, stamp_ns: int) -> list[bytes]:
        ts = self.timestamp(stamp_ns)
        nals = [n for n in split_annexb(access_unit) if n[0] & 0x1F != 9]  # drop AUDs
        packets: list[bytes] = []
        for k, nal in enumerate(nals):
            last_nal = k == len(nals) - 1
            if len(nal) <= self.mtu:
                packets.append(self._header(last_nal, ts) + nal)
                continue
            indicator = (nal[0] & 0xE0) | NAL_FU_A
            body, kind = nal[1:], nal[0] & 0x1F
            chunk = self.mtu - 2
            for off in range(0, len(body), chunk):
                start, end = off == 0, off + chunk >= len(body)
                fu_header = (0x80 if start else 0) | (0x40 if end else 0) | kind
                packets.append(
                    self._header(last_nal and end, ts)
                    + bytes([indicator, fu_header])
                    + body[off : off + chunk]
                )
        return packets


class RtpStreamer:
    """Encode frames and send them as RTP/H.264 to ``udp://HOST:PORT``."""

    def __init__(
        self,
        url: str,
        width: int,
        height: int,
        fps: float,
        *,
        seed: int = 0,
        on_access_unit: Callable[[AccessUnit], None] | None = None,
    ) -> None:
        self.host, self.port = parse_video_url(url)
        try:
            self.addr = (socket.gethostbyname(self.host), self.port)
        except OSError as exc:
            msg = f"bad video URL {url!r}: cannot resolve {self.host}"
            raise LockctlError(msg) from exc
        self.encoder = H264Encoder(width, height, fps)
        rng = random.Random(seed)  # RFC 3550 wants random SSRC/seq/ts; seeded to be repeatable
        self.packetizer = RtpPacketizer(
            ssrc=rng.getrandbits(32), seq0=rng.getrandbits(16), ts0=rng.getrandbits(32)
        )
        self.on_access_unit = on_access_unit
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_SNDBUF, 1 << 20)
        self.frames = self.packets = self.bytes = self.send_errors = 0

    def sdp(self) -> str:
        sps, pps = self.encoder.sps, self.encoder.pps
        sprop = ",".join(base64.b64encode(x).decode() for x in (sps, pps))
        return (
            "v=0\r\n"
            f"o=- 0 0 IN IP4 {self.addr[0]}\r\n"
            "s=rovlock sim camera\r\n"
            f"c=IN IP4 {self.addr[0]}\r\n"
            "t=0 0\r\n"
            f"m=video {self.port} RTP/AVP {PAYLOAD_TYPE}\r\n"
            f"a=rtpmap:{PAYLOAD_TYPE} H264/{CLOCK_HZ}\r\n"
            f"a=fmtp:{PAYLOAD_TYPE} packetization-mode=1;profile-level-id={sps[1:4].hex()};"
            f"sprop-parameter-sets={sprop}\r\n"
            f"a=framerate:{self.encoder.fps:g}\r\n"
        )

    def send_frame(self, frame_bgr: np.ndarray, stamp_ns: int) -> list[AccessUnit]:
        units = self.encoder.encode(frame_bgr, stamp_ns)
        for unit in units:
            for pkt in self.packetizer.packetize(unit.data, stamp_ns):
                try:
                    self.sock.sendto(pkt, self.addr)
                except OSError as exc:
                    if exc.errno not in (errno.ECONNREFUSED, errno.ENOBUFS, errno.EAGAIN):
                        raise
                    self.send_errors += 1
                self.packets += 1
                self.bytes += len(pkt)
            self.frames += 1
            if self.on_access_unit is not None:
                self.on_access_unit(unit)
        return units

    def close(self) -> None:
        self.sock.close()
