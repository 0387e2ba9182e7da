"""Video sources for the engine, each keeping the one rule of recording.

Every source yields :class:`VideoFrame`: ``(seq, stamp_ns, fmt, data, frame_bgr, ...)``
where ``data`` is what the recorder stores and ``frame_bgr`` is the decode of
exactly ``data``:

- :class:`~lockctl.video.rtp_source.RtpH264Source` receives BlueOS' H.264 RTP (RFC 6184:
  single NAL, STAP-A, FU-A) on a UDP port itself, orders it in a jitter buffer
  (``lockctl.video.jitter``) and assembles one Annex-B access unit per frame; the frame
  is PyAV's decode of those bytes.  Depacketising by hand (rather than through
  ffmpeg's RTP demuxer) keeps the bytes, the loss accounting and the decode in
  our hands and SPS/PPS in-band: every IDR unit is made self-contained (SPS and
  PPS prepended when the sender left them to the SDP), so a recording that
  starts at any keyframe decodes on its own.  ``rtp://HOST:PORT?latency_ms=50&
  max_packets=512&damage=conceal`` sets the jitter window and the damage policy.
- :class:`OpenCvSource` (a file, a device, an RTSP URL) and
  :class:`RawFrameSource` (raw pixels, e.g. the simulator's in-process camera)
  JPEG-encode each frame once at q90; the frame is ``cv2.imdecode`` of that JPEG.

:func:`lockctl.video.frames.decode_jpeg` and :class:`lockctl.video.frames.H264Decoder` are
what replay must use too.
"""

from __future__ import annotations

import base64
import queue
import re
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from lockctl.errors import LockctlError
from lockctl.video.frames import VideoFrame, decode_jpeg, encode_jpeg
from lockctl.video.jitter import JitterConfig
from lockctl.video.protocol import VideoSource
from lockctl.video.rtp_source import POLICIES, RtpH264Source
from recorder.h264 import START_CODE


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

    describe = "raw frames"

    def open(self) -> None:
        pass

    def close(self) -> None:
        pass

    def counters(self) -> dict[str, int]:
        return {}

    def metadata(self) -> dict[str, Any]:
        return {}


class RawFrameSource(JpegSource):
    """Raw BGR frames from a queue of ``(frame_bgr, stamp_ns)`` (the in-process camera)."""

    def __init__(
        self,
        frames: queue.Queue[tuple[Any, ...]],
        *,
        describe: str = "raw frames",
        clock: Callable[[], int] = time.time_ns,
        monotonic: Callable[[], int] = time.monotonic_ns,
    ) -> None:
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

    def __init__(
        self,
        url: str,
        *,
        clock: Callable[[], int] = time.time_ns,
        monotonic: Callable[[], int] = time.monotonic_ns,
    ) -> None:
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


def parse_sdp(text: str) -> tuple[int, int | None, bytes]:
    """(port, payload type, Annex-B SPS/PPS) of the first H.264 video in an SDP text."""
    m = re.search(r"^m=video\s+(\d+)\s+RTP/AVP\s+(\d+)", text, re.M)
    if not m:
        msg = "SDP has no 'm=video PORT RTP/AVP PT' line"
        raise LockctlError(msg)
    port, pt = int(m.group(1)), int(m.group(2))
    check_port(port, "SDP m=video")
    if pt > 127:
        msg = f"SDP m=video payload type {pt} must be within 0..127"
        raise LockctlError(msg)
    sprop = b""
    sp = re.search(r"sprop-parameter-sets=([A-Za-z0-9+/=,]+)", text)
    if sp:
        try:
            sprop = b"".join(START_CODE + base64.b64decode(s) for s in sp.group(1).split(",") if s)
        except ValueError:
            sprop = b""
    return port, pt, sprop


#: an SDP is a few hundred bytes; more than this is not one (a link to /dev/zero, a log)
SDP_MAX_BYTES = 64 * 1024


def check_port(port: int, where: str) -> None:
    """A UDP port to listen on: 1..65535 (0 would be a random port no sender knows)."""
    if not 1 <= port <= 65535:
        msg = f"{where} port {port} must be within 1..65535"
        raise LockctlError(msg)


def read_sdp(path: str) -> str:
    """An SDP file's text, read at most ``SDP_MAX_BYTES`` (+1) so that a file that never
    ends (``/dev/zero``, a FIFO) is refused instead of read whole; never blocks on a FIFO
    without a writer (opened non-blocking)."""
    import os

    try:
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0))
        with os.fdopen(fd, "rb") as fh:
            data = fh.read(SDP_MAX_BYTES + 1) or b""
    except BlockingIOError:  # a FIFO with a writer that has written nothing yet
        data = b""
    except OSError as exc:
        msg = f"cannot read SDP file {path}: {exc.strerror or exc}"
        raise LockctlError(msg) from None
    if len(data) > SDP_MAX_BYTES:
        msg = f"SDP file {path} is longer than {SDP_MAX_BYTES // 1024} KiB: not an SDP"
        raise LockctlError(msg)
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        msg = f"cannot read SDP file {path}: {exc}"
        raise LockctlError(msg) from None


def _rtp_options(url: str, query: str) -> dict[str, Any]:
    """``latency_ms``, ``max_packets`` and ``damage`` from an rtp:// URL's query."""
    from urllib.parse import parse_qsl

    opts = dict(parse_qsl(query, keep_blank_values=True))
    unknown = sorted(set(opts) - {"latency_ms", "max_packets", "damage"})
    if unknown:
        msg = f"video URL {url!r}: unknown option {unknown[0]!r} (latency_ms, max_packets, damage)"
        raise LockctlError(msg)
    try:
        jitter = JitterConfig(
            latency_ms=float(opts.get("latency_ms", 50.0)),
            max_packets=int(opts.get("max_packets", 512)),
        )
    except ValueError:
        msg = f"video URL {url!r}: latency_ms and max_packets must be numbers"
        raise LockctlError(msg) from None
    policy = opts.get("damage", "conceal")
    if policy not in POLICIES:
        msg = f"video URL {url!r}: damage={policy!r}, expected one of {', '.join(POLICIES)}"
        raise LockctlError(msg)
    return {"jitter": jitter, "policy": policy}


AV_SUFFIXES = (".h264", ".264", ".mp4", ".mkv", ".mov", ".avi", ".mjpeg", ".mjpg", ".ts")


def _av_source(url: str, **kw: Any) -> VideoSource:
    from urllib.parse import parse_qsl, urlsplit

    from lockctl.video.av_source import AvSource

    parts = urlsplit(url)
    opts = dict(parse_qsl(parts.query)) if url.startswith(("rtsp://", "rtsps://")) else {}
    unknown = sorted(set(opts) - {"transport"})
    if unknown:
        msg = f"video URL {url!r}: unknown option {unknown[0]!r} (transport=tcp|udp)"
        raise LockctlError(msg)
    bare = parts._replace(query="").geturl() if opts else url
    return AvSource(bare, rtsp_transport=opts.get("transport", "tcp"), **kw)


def _rtp_url(url: str, **kw: Any) -> VideoSource:
    m = re.fullmatch(r"rtp://([^:/?]*):(\d{1,5})/?(?:\?(.*))?", url)
    if not m:
        msg = f"malformed video URL {url!r}: expected rtp://HOST:PORT, e.g. rtp://0.0.0.0:5600"
        raise LockctlError(msg)
    check_port(int(m.group(2)), f"video URL {url!r}:")
    opts = _rtp_options(url, m.group(3) or "")
    return RtpH264Source(int(m.group(2)), host=m.group(1) or "0.0.0.0", **opts, **kw)


def _sdp_file(url: str, **kw: Any) -> VideoSource:
    port, pt, sprop = parse_sdp(read_sdp(url))
    return RtpH264Source(port, payload_type=pt, sprop=sprop, **kw)


@dataclass(frozen=True)
class SourceKind:
    """One kind of video source: which URLs it takes, and how it opens one."""

    name: str
    takes: Callable[[str], bool]
    open: Callable[..., VideoSource]
    example: str


#: the video sources, first match wins (the last takes anything: OpenCV's VideoCapture).
#: A new source is one module with a class following ``VideoSource`` plus one entry here.
VIDEO_SOURCES: tuple[SourceKind, ...] = (
    SourceKind(
        "pyav",
        lambda url: url.startswith(("rtsp://", "rtsps://")) or url.lower().endswith(AV_SUFFIXES),
        _av_source,
        "rtsp://192.168.2.2:8554/cam, run.h264, run.mp4 (PyAV: packets kept as they came)",
    ),
    SourceKind("rtp", lambda url: url.startswith("rtp://"), _rtp_url, "rtp://0.0.0.0:5600"),
    SourceKind("sdp", lambda url: url.endswith(".sdp"), _sdp_file, "stream.sdp (RTP H.264)"),
    SourceKind("opencv", lambda url: True, OpenCvSource, "0 (a device), other files"),
)


def open_source(url: str, **kw: Any) -> VideoSource:
    """The ``VideoSource`` of ``url``, by the first of ``VIDEO_SOURCES`` that takes it:
    ``rtsp://`` and H.264/MJPEG files -> PyAV's demuxer (``lockctl.video.av_source``),
    ``rtp://HOST:PORT`` or an ``.sdp`` file -> RTP H.264, anything else (a device number,
    other files) -> OpenCV."""
    kind = next(k for k in VIDEO_SOURCES if k.takes(url))
    return kind.open(url, **kw)
