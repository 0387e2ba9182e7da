"""A camera frame as the engine gets it, and the codecs of the one rule of recording: the
tracker sees the decode of exactly the bytes recorded (JPEG q90 for raw pixels, the
stream's own H.264 access units otherwise)."""

from __future__ import annotations

from typing import NamedTuple, Protocol

import cv2
import numpy as np

from lockctl.errors import LockctlError
from recorder.formats import frame_format

JPEG_QUALITY = 90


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
    lost_packets: int = 0  # RTP packets lost next to this frame's (lockctl.video.rtp_source)
    damage: str = ""  # "" | "loss" (its data incomplete) | "reference" (decoded from a damaged one)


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


class ImageDecoder:
    """The decode of a frame that stands alone (JPEG): None for bytes that do not decode."""

    def decode(self, data: bytes) -> np.ndarray | None:
        try:
            return decode_jpeg(data)
        except LockctlError:
            return None


class FrameDecoder(Protocol):
    def decode(self, data: bytes) -> np.ndarray | None: ...


def frame_decoder(fmt: str) -> FrameDecoder:
    """The decoder of a recorded frame format (``recorder.formats.FRAME_FORMATS``): one
    instance per stream for a format decoded in order (H.264), stateless otherwise."""
    if frame_format(fmt).in_order:
        return H264Decoder()
    return ImageDecoder()
