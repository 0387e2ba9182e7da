"""Video sources for the engine, each keeping the one rule of recording.

Every source yields :class:`VideoFrame`: ``(seq, stamp_ns, fmt, data, frame_bgr, ...)``
where ``data`` is what the recorder stores and ``frame_bgr`` is the decode of
exactly ``data``:

- :class:`RtpH264Source` receives BlueOS' H.264 RTP (RFC 6184: single NAL,
  STAP-A, FU-A) on a UDP port itself and assembles one Annex-B access unit per
  frame; the frame is PyAV's decode of those bytes.  Depacketising by hand
  (rather than through ffmpeg's RTP demuxer) keeps the bytes and the decode in
  our hands and SPS/PPS in-band: every IDR unit is made self-contained (SPS and
  PPS prepended when the sender left them to the SDP), so a recording that
  starts at any keyframe decodes on its own.
- :class:`OpenCvSource` (a file, a device, an RTSP URL) and
  :class:`RawFrameSource` (raw pixels, e.g. the simulator's in-process camera)
  JPEG-encode each frame once at q90; the frame is ``cv2.imdecode`` of that JPEG.

:func:`decode_jpeg` and :class:`H264Decoder` are what replay must use too.
"""

from __future__ import annotations

import base64
import queue
import re
import socket
import struct
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any, NamedTuple

import cv2
import numpy as np

from lockctl.errors import LockctlError

JPEG_QUALITY = 90
RESIZE_METHOD = "INTER_AREA"  # recorded; replay resizes the same way
_START = b"\x00\x00\x00\x01"


class VideoFrame(NamedTuple):
    seq: int
    stamp_ns: int  # capture time where known, else receive time (wall clock)
    fmt: str  # "jpeg" | "h264"
    data: bytes  # the recorded bytes
    frame_bgr: np.ndarray | None  # decode of data; None when it decodes to no picture
    width: int
    height: int
    keyframe: bool  # a recording may start here
    arrival_ns: int  # monotonic ns when the decoded frame was ready
    rtp_ts: int = -1


def decode_jpeg(data: bytes) -> np.ndarray:
    img = cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_COLOR)
    if img is None:
        msg = "undecodable JPEG frame"
        raise LockctlError(msg)
    return img


def encode_jpeg(frame_bgr: np.ndarray, quality: int = JPEG_QUALITY) -> bytes:
    ok, buf = cv2.imencode(".jpg", frame_bgr, [cv2.IMWRITE_JPEG_QUALITY, quality])
    if not ok:
        msg = "JPEG encoding failed"
        raise LockctlError(msg)
    return buf.tobytes()


def resize_for_tracker(frame: np.ndarray, size: tuple[int, int] | None) -> np.ndarray:
    """Deterministic resize to the tracker's working size (w, h); None keeps the frame."""
    if size is None or (frame.shape[1], frame.shape[0]) == tuple(size):
        return frame
    return cv2.resize(frame, (int(size[0]), int(size[1])), interpolation=cv2.INTER_AREA)


class H264Decoder:
    """PyAV H.264 decode of one Annex-B access unit at a time, no frame delay."""

    def __init__(self) -> None:
        import av

        self._av = av
        self._ctx = av.CodecContext.create("h264", "r")
        self._ctx.thread_count = 1  # frame threading would delay output by N-1 frames

    def decode(self, data: bytes) -> np.ndarray | None:
        try:
            frames = self._ctx.decode(self._av.Packet(data))
        except self._av.error.FFmpegError:
            return None  # e.g. P-frames before the first keyframe
        return frames[-1].to_ndarray(format="bgr24") if frames else None


class JpegSource:
    """Base of the raw-pixel sources: encode once, decode what was encoded."""

    def __init__(self, clock: Callable[[], int], monotonic: Callable[[], int]) -> None:
        self._clock, self._mono = clock, monotonic
        self._seq = 0
        self.ended = False

    def _frame(self, raw: np.ndarray, stamp_ns: int | None) -> VideoFrame:
        stamp = self._clock() if stamp_ns is None else stamp_ns
        data = encode_jpeg(raw)
        img = decode_jpeg(data)
        self._seq += 1
        h, w = img.shape[:2]
        return VideoFrame(self._seq, stamp, "jpeg", data, img, w, h, True, self._mono())

    def open(self) -> None:
        pass

    def close(self) -> None:
        pass


class RawFrameSource(JpegSource):
    """Raw BGR frames from a queue of ``(frame_bgr, stamp_ns)`` (the in-process camera)."""

    def __init__(self, frames: queue.Queue, *, describe: str = "raw frames",
                 clock: Callable[[], int] = time.time_ns,
                 monotonic: Callable[[], int] = time.monotonic_ns) -> None:  # fmt: skip
        super().__init__(clock, monotonic)
        self._q, self.describe = frames, describe

    def read(self, timeout_s: float) -> VideoFrame | None:
        try:
            item = self._q.get(timeout=timeout_s)
        except queue.Empty:
            return None
        return self._frame(item[0], int(item[1]) if len(item) > 1 else None)


class OpenCvSource(JpegSource):
    """Anything cv2.VideoCapture opens; files are paced at their frame rate."""

    def __init__(self, url: str, *, clock: Callable[[], int] = time.time_ns,
                 monotonic: Callable[[], int] = time.monotonic_ns) -> None:  # fmt: skip
        super().__init__(clock, monotonic)
        self.describe = url
        self._url = url
        self._cap: cv2.VideoCapture | None = None
        self._period_ns = 0
        self._next_ns = 0

    def open(self) -> None:
        target: int | str = int(self._url) if self._url.isdigit() else self._url
        cap = cv2.VideoCapture(target)
        if not cap.isOpened():
            msg = f"cannot open video {self._url!r}"
            raise LockctlError(msg)
        self._cap = cap
        if Path(self._url).is_file():
            fps = cap.get(cv2.CAP_PROP_FPS) or 30.0
            self._period_ns = int(1e9 / fps)

    def read(self, timeout_s: float) -> VideoFrame | None:
        if self._cap is None or self.ended:
            time.sleep(timeout_s)
            return None
        if self._period_ns:
            wait = (self._next_ns - self._mono()) / 1e9
            if wait > 0:
                time.sleep(min(wait, timeout_s))
                if wait > timeout_s:
                    return None
            self._next_ns = max(self._next_ns + self._period_ns, self._mono())
        ok, raw = self._cap.read()
        if not ok:
            self.ended = True
            return None
        return self._frame(raw, None)

    def close(self) -> None:
        if self._cap is not None:
            self._cap.release()


class RtpH264Source:
    """H.264 over RTP on a UDP port (BlueOS: port 5600, payload 96)."""

    def __init__(self, port: int, *, host: str = "0.0.0.0", payload_type: int | None = None,
                 sprop: bytes = b"", clock: Callable[[], int] = time.time_ns,
                 monotonic: Callable[[], int] = time.monotonic_ns) -> None:  # fmt: skip
        self.describe = f"rtp://{host}:{port}"
        self._addr, self._pt = (host, port), payload_type
        self._sps_pps = sprop  # Annex-B SPS+PPS from the SDP, or the last seen in-band
        self._clock, self._mono = clock, monotonic
        self._sock: socket.socket | None = None
        self._decoder = H264Decoder()
        self._seq = 0
        self._nals: list[bytes] = []
        self._fu: bytearray | None = None
        self._ts: int | None = None
        self._first_ns = 0
        self._rtp_seq: int | None = None
        self.lost_packets = 0
        self.ended = False

    def open(self) -> None:
        sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4 << 20)  # a 1080p IDR is ~200 KB
        try:
            sock.bind(self._addr)
        except OSError as exc:
            sock.close()
            msg = f"cannot listen for video on {self.describe}: {exc.strerror or exc}"
            raise LockctlError(msg) from None
        self._sock = sock

    def close(self) -> None:
        if self._sock is not None:
            self._sock.close()
            self._sock = None

    def read(self, timeout_s: float) -> VideoFrame | None:
        """The next whole access unit, or None when none completed within the timeout."""
        assert self._sock is not None, "open() first"
        deadline = self._mono() + int(timeout_s * 1e9)
        while True:
            left = (deadline - self._mono()) / 1e9
            if left <= 0:
                return None
            self._sock.settimeout(left)
            try:
                pkt = self._sock.recv(65536)
            except TimeoutError:
                return None
            except OSError:
                return None
            unit = self._packet(pkt)
            if unit is not None:
                return unit

    def _packet(self, pkt: bytes) -> VideoFrame | None:
        if len(pkt) < 12 or pkt[0] >> 6 != 2:
            return None
        marker, pt = pkt[1] >> 7, pkt[1] & 0x7F
        if self._pt is not None and pt != self._pt:
            return None
        seq, ts = struct.unpack_from("!HI", pkt, 2)
        off = 12 + 4 * (pkt[0] & 0x0F)
        if pkt[0] & 0x10:  # header extension
            off += 4 + 4 * struct.unpack_from("!H", pkt, off + 2)[0]
        end = len(pkt) - (pkt[-1] if pkt[0] & 0x20 else 0)
        payload = pkt[off:end]
        if self._rtp_seq is not None and seq != (self._rtp_seq + 1) & 0xFFFF:
            self.lost_packets += (seq - self._rtp_seq - 1) & 0xFFFF
        self._rtp_seq = seq
        out = None
        if self._ts is not None and ts != self._ts and self._nals:
            out = self._emit()  # the marker of the previous unit was lost
        if self._ts != ts:
            self._ts, self._first_ns = ts, self._clock()
        self._depacketise(payload)
        if marker:
            return self._emit()
        return out

    def _depacketise(self, p: bytes) -> None:
        if not p:
            return
        kind = p[0] & 0x1F
        if 1 <= kind <= 23:
            self._nals.append(p)
        elif kind == 24:  # STAP-A: 16-bit sizes
            i = 1
            while i + 2 <= len(p):
                (n,) = struct.unpack_from("!H", p, i)
                self._nals.append(p[i + 2 : i + 2 + n])
                i += 2 + n
        elif kind == 28 and len(p) > 2:  # FU-A
            start, stop = p[1] & 0x80, p[1] & 0x40
            if start:
                self._fu = bytearray([(p[0] & 0xE0) | (p[1] & 0x1F)])
            if self._fu is not None:
                self._fu += p[2:]
                if stop:
                    self._nals.append(bytes(self._fu))
                    self._fu = None

    def _emit(self) -> VideoFrame | None:
        nals, self._nals, self._fu = self._nals, [], None
        types = [n[0] & 0x1F for n in nals if n]
        if 7 in types and 8 in types:
            self._sps_pps = b"".join(_START + n for n in nals if n and n[0] & 0x1F in (7, 8))
        key = 5 in types
        data = b"".join(_START + n for n in nals if n)
        if key and 7 not in types and self._sps_pps:
            data = self._sps_pps + data  # self-contained keyframe (see the module docstring)
        img = self._decoder.decode(data)
        self._seq += 1
        h, w = img.shape[:2] if img is not None else (0, 0)
        return VideoFrame(self._seq, self._first_ns, "h264", data, img, w, h, key,
                          self._mono(), self._ts or 0)  # fmt: skip


def parse_sdp(text: str) -> tuple[int, int | None, bytes]:
    """(port, payload type, Annex-B SPS/PPS) of the first H.264 video in an SDP text."""
    m = re.search(r"^m=video\s+(\d+)\s+RTP/AVP\s+(\d+)", text, re.M)
    if not m:
        msg = "SDP has no 'm=video PORT RTP/AVP PT' line"
        raise LockctlError(msg)
    port, pt = int(m.group(1)), int(m.group(2))
    sprop = b""
    sp = re.search(r"sprop-parameter-sets=([A-Za-z0-9+/=,]+)", text)
    if sp:
        try:
            sprop = b"".join(_START + base64.b64decode(s) for s in sp.group(1).split(",") if s)
        except ValueError:
            sprop = b""
    return port, pt, sprop


def open_source(url: str, **kw: Any) -> RtpH264Source | OpenCvSource:
    """``rtp://HOST:PORT`` or an ``.sdp`` file -> RTP H.264; anything else -> OpenCV."""
    m = re.fullmatch(r"rtp://([^:/]*):(\d{1,5})/?", url)
    if m:
        return RtpH264Source(int(m.group(2)), host=m.group(1) or "0.0.0.0", **kw)
    if url.startswith("rtp://"):
        msg = f"malformed video URL {url!r}: expected rtp://HOST:PORT, e.g. rtp://0.0.0.0:5600"
        raise LockctlError(msg)
    if url.endswith(".sdp"):
        try:
            text = Path(url).read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError) as exc:
            msg = f"cannot read SDP file {url}: {getattr(exc, 'strerror', None) or exc}"
            raise LockctlError(msg) from None
        port, pt, sprop = parse_sdp(text)
        return RtpH264Source(port, payload_type=pt, sprop=sprop, **kw)
    return OpenCvSource(url, **kw)
