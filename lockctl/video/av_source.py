"""Compressed sources through PyAV's demuxer, recorded as they came (no re-encoding).

:class:`AvSource` opens a file or an RTSP URL with FFmpeg's demuxer and hands on each
packet as the camera made it:

- **H.264** (files: raw ``.h264``, MP4, MKV, ...; RTSP): each packet is one access unit,
  recorded on ``/camera/video``.  Packets already in Annex B are kept byte for byte; MP4
  and MKV store length-prefixed NAL units (AVCC), which FFmpeg's ``h264_mp4toannexb``
  turns into Annex B (what ``foxglove_msgs/CompressedVideo`` carries).  A keyframe that
  lacks SPS/PPS gets the stream's (the same rule as RTP): a recording may start at any
  keyframe and decode on its own.  The frame is ``H264Decoder``'s decode of those bytes.
- **MJPEG** (MJPEG files; a UVC camera's MJPEG as FFmpeg reads it): the camera's own JPEG
  bytes go to ``/camera/image/compressed``; the frame is ``decode_jpeg`` of them.
- anything else is decoded and JPEG-encoded once, like a raw-pixel source.

Files are paced at their frame rate.  RTSP: ``rtsp_transport`` tcp (default) or udp; an
unreachable or wrong URL is one LockctlError within ``open_timeout_s``; a stream that
breaks (the server restarts, or nothing comes for 1 s) is reopened every ``retry_s`` until
it answers, and frames resume at its first keyframe.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np

from lockctl.errors import LockctlError
from lockctl.video.frames import H264Decoder, VideoFrame, decode_jpeg, encode_jpeg
from recorder.h264 import NAL_IDR, NAL_PPS, NAL_SPS, nal_types, parameter_sets

READ_TIMEOUT_S = 1.0  # a live stream silent this long is broken: reopen it


class AvSource:
    """A file or RTSP stream through PyAV's demuxer (see the module docstring)."""

    def __init__(
        self,
        url: str,
        *,
        rtsp_transport: str = "tcp",
        open_timeout_s: float = 5.0,
        retry_s: float = 0.5,
        clock: Callable[[], int] = time.time_ns,
        monotonic: Callable[[], int] = time.monotonic_ns,
    ) -> None:
        if rtsp_transport not in ("tcp", "udp"):
            msg = f"RTSP transport {rtsp_transport!r}: tcp or udp"
            raise LockctlError(msg)
        self.describe = url
        self._url, self._transport = url, rtsp_transport
        self._live = url.startswith(("rtsp://", "rtsps://"))
        self._open_timeout, self._retry_ns = open_timeout_s, int(retry_s * 1e9)
        self._clock, self._mono = clock, monotonic
        self._container: Any = None
        self._packets: Iterator[Any] | None = None
        self._bsf: Any = None
        self._decoder: Any = None
        self.codec = ""
        self._sps_pps = b""
        self._need_key = True
        self._period_ns = 0
        self._next_ns = 0
        self._retry_at = 0
        self._seq = 0
        self.reconnects = 0
        self.packets = 0
        self.ended = False

    # -- opening --------------------------------------------------------------------------
    def open(self) -> None:
        """Open now: a one-line LockctlError when it cannot be opened."""
        self._open()

    def _open(self) -> None:
        import av

        opts = {"rtsp_transport": self._transport} if self._live else {}
        try:
            # a read blocks at most READ_TIMEOUT_S: the engine's close joins the video
            # thread within 2 s, and closing the container under a read would crash
            container = av.open(
                self._url, options=opts, timeout=(self._open_timeout, READ_TIMEOUT_S)
            )
        except (av.error.FFmpegError, OSError) as exc:
            msg = f"cannot open video {self._url!r}: {_reason(exc)}"
            raise LockctlError(msg) from None
        if not container.streams.video:
            container.close()
            msg = f"cannot open video {self._url!r}: no video stream in it"
            raise LockctlError(msg)
        stream = container.streams.video[0]
        self._container, self._packets = container, container.demux(stream)
        self.codec = stream.codec_context.name
        self._setup(stream)
        self._need_key = True

    def _setup(self, stream: Any) -> None:
        extra = bytes(stream.codec_context.extradata or b"")
        self._bsf = None
        if self.codec == "h264":
            self._decoder = self._decoder or H264Decoder()
            if extra[:1] == b"\x01":  # avcC: length-prefixed packets, SPS/PPS out of band
                from av.bitstream import BitStreamFilterContext

                self._bsf = BitStreamFilterContext("h264_mp4toannexb", stream)
            elif extra:
                self._sps_pps = self._sps_pps or extra
        elif self.codec != "mjpeg":
            import av

            self._decoder = av.CodecContext.create(self.codec, "r")
            self._decoder.extradata = extra or None
        rate = stream.average_rate or stream.guessed_rate
        if Path(self._url).is_file() and rate:
            self._period_ns = int(1e9 / float(rate))

    def close(self) -> None:
        if self._container is not None:
            self._container.close()
            self._container = self._packets = None

    # -- reading --------------------------------------------------------------------------
    def read(self, timeout_s: float) -> VideoFrame | None:
        """The next frame (a ``VideoFrame``), or None (nothing yet, or reconnecting)."""
        if self.ended:
            time.sleep(timeout_s)
            return None
        if self._packets is None and not self._reconnect(timeout_s):
            return None
        if self._period_ns and not self._paced(timeout_s):
            return None
        try:
            packet = next(self._packets)  # type: ignore[arg-type]
        except StopIteration:
            packet = None
        except Exception:  # noqa: BLE001 - a broken stream: FFmpeg's errors, EOF
            packet = None
        if packet is None or packet.size == 0 and packet.dts is None:
            self._lost()
            return None
        return self._handle(packet)

    def _paced(self, timeout_s: float) -> bool:
        wait = (self._next_ns - self._mono()) / 1e9
        if wait > 0:
            time.sleep(min(wait, timeout_s))
            if wait > timeout_s:
                return False
        self._next_ns = max(self._next_ns + self._period_ns, self._mono())
        return True

    def _lost(self) -> None:
        """End of a file; for a live stream a break: reopen from the next read on."""
        if not self._live:
            self.ended = True
            return
        self.close()
        self._retry_at = self._mono()

    def _reconnect(self, timeout_s: float) -> bool:
        now = self._mono()
        if now < self._retry_at:
            time.sleep(min(timeout_s, (self._retry_at - now) / 1e9))
            return False
        try:
            self._open()
        except LockctlError:
            self._retry_at = self._mono() + self._retry_ns
            return False
        self.reconnects += 1
        return True

    def _handle(self, packet: Any) -> VideoFrame | None:
        self.packets += 1
        if packet.size == 0:
            return None
        if self.codec == "mjpeg":
            data = bytes(packet)
            return self._frame("jpeg", data, decode_jpeg(data), True)
        if self.codec != "h264":
            return self._reencode(packet)
        units = self._bsf.filter(packet) if self._bsf is not None else [packet]
        out = None
        for unit in units:
            out = self._h264(bytes(unit), bool(packet.is_keyframe)) or out
        return out

    def _h264(self, data: bytes, key: bool) -> VideoFrame | None:
        types = nal_types(data)
        key = key or NAL_IDR in types
        if NAL_SPS in types and NAL_PPS in types:
            self._sps_pps = parameter_sets(data)
        elif key and self._sps_pps:
            data = self._sps_pps + data  # a recording may start at any keyframe
        if self._need_key and not key:
            return None  # (after a reconnect) nothing decodes before a keyframe
        self._need_key = False
        return self._frame("h264", data, self._decoder.decode(data), key)

    def _reencode(self, packet: Any) -> VideoFrame | None:
        frames = self._decoder.decode(packet)
        if not frames:
            return None
        data = encode_jpeg(frames[-1].to_ndarray(format="bgr24"))
        return self._frame("jpeg", data, decode_jpeg(data), True)

    def _frame(self, fmt: str, data: bytes, img: np.ndarray | None, key: bool) -> VideoFrame:
        self._seq += 1
        h, w = img.shape[:2] if img is not None else (0, 0)
        return VideoFrame(self._seq, self._clock(), fmt, data, img, w, h, key, self._mono())

    def counters(self) -> dict[str, int]:
        return {"packets": self.packets, "reconnects": self.reconnects}

    def metadata(self) -> dict[str, Any]:
        meta: dict[str, Any] = {"codec": self.codec, "demuxer": "pyav"}
        if self._live:
            meta["rtsp_transport"] = self._transport
        return meta


def _reason(exc: BaseException) -> str:
    text = getattr(exc, "strerror", None) or str(exc)
    return " ".join(str(text).split())[:200]
