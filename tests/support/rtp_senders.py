"""Third-party H.264 RTP senders for the loss tests: ffmpeg's RTP muxer (through PyAV) and
GStreamer's rtph264pay (gst-launch-1.0, a subprocess).  Both send to 127.0.0.1 only and
stop by themselves after a fixed number of frames."""

from __future__ import annotations

import functools
import shutil
import subprocess
import threading
import time
from typing import Any

import cv2
import numpy as np


def scene(i: int, w: int, h: int) -> np.ndarray:
    """A textured pool-floor-like picture panning 2 px a frame, with a target block."""
    big = _texture(w, h)
    dx = (2 * i) % 32
    img = np.ascontiguousarray(big[:h, dx : dx + w])
    img[h // 3 : h // 3 + 96, w // 3 + i : w // 3 + i + 96] = (30, 200, 240)
    return img


@functools.cache
def _texture(w: int, h: int) -> np.ndarray:
    rng = np.random.default_rng(5)
    tile = rng.integers(40, 220, (h // 8 + 2, w // 8 + 6, 3), dtype=np.uint8)
    big = tile.repeat(8, axis=0).repeat(8, axis=1)
    return big + rng.integers(0, 12, big.shape, dtype=np.uint8)  # fine grain to code


class FfmpegRtpSender:
    """libx264 (ultrafast, zerolatency, fixed GOP) muxed by ffmpeg's RTP muxer, paced in
    real time.  The frames are encoded up front so the pace does not hang on the encoder."""

    def __init__(
        self,
        port: int,
        *,
        size: tuple[int, int] = (1280, 720),
        fps: int = 30,
        frames: int = 90,
        gop: int = 30,
        pkt_size: int = 1200,
        kbps: int = 3000,
    ) -> None:
        import av

        self.fps, self.gop, self.count = fps, gop, frames
        self._out: Any = av.open(
            f"rtp://127.0.0.1:{port}", "w", format="rtp", options={"pkt_size": str(pkt_size)}
        )
        st = self._out.add_stream("libx264", rate=fps)
        st.width, st.height, st.pix_fmt = size[0], size[1], "yuv420p"
        st.options = {
            "preset": "ultrafast",
            "tune": "zerolatency",
            "x264-params": f"keyint={gop}:min-keyint={gop}:scenecut=0:threads=1:"
            f"bitrate={kbps}:vbv-maxrate={kbps}:vbv-bufsize={kbps // 2}",
        }
        self.packets: list[Any] = []
        for i in range(frames):
            yuv = cv2.cvtColor(scene(i, *size), cv2.COLOR_BGR2YUV_I420)  # swscale is slower
            frame = av.VideoFrame.from_ndarray(yuv, format="yuv420p")
            frame.pts = i
            self.packets += st.encode(frame)
        self.packets += st.encode(None)
        self.sent = 0
        self.on_frame: Any = None  # called with the frame index before it is sent
        self.done = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    def start(self) -> FfmpegRtpSender:
        self._thread.start()
        return self

    def _run(self) -> None:
        t0 = time.monotonic()
        try:
            for i, p in enumerate(self.packets):
                delay = t0 + i / self.fps - time.monotonic()
                if delay > 0:
                    time.sleep(delay)
                if self.on_frame is not None:
                    self.on_frame(i)
                self._out.mux(p)
                self.sent += 1
        finally:
            self._out.close()
            self.done.set()

    def join(self, timeout: float) -> None:
        self._thread.join(timeout)


def gst_available() -> str:
    """'' when gst-launch-1.0 with x264enc and rtph264pay is here, else why not."""
    if shutil.which("gst-launch-1.0") is None:
        return "gst-launch-1.0 not installed (Debian: gstreamer1.0-tools)"
    for element, pkg in (
        ("x264enc", "gstreamer1.0-plugins-ugly"),
        ("rtph264pay", "gstreamer1.0-plugins-good"),
    ):
        probe = subprocess.run(["gst-inspect-1.0", element], capture_output=True, check=False)
        if probe.returncode != 0:
            return f"GStreamer element {element} missing (Debian: {pkg})"
    return ""


def gst_rtp_sender(
    port: int,
    *,
    size: tuple[int, int] = (1280, 720),
    fps: int = 30,
    frames: int = 90,
    gop: int = 30,
    live: bool = True,
) -> subprocess.Popen[bytes]:
    """The issue's BlueOS-like pipeline: videotestsrc ! x264enc tune=zerolatency !
    rtph264pay config-interval=10 pt=96 ! udpsink, live (paced), ``frames`` frames."""
    w, h = size
    pipeline = (
        f"videotestsrc is-live={str(live).lower()} num-buffers={frames} pattern=smpte "
        "horizontal-speed=2 "
        f"! video/x-raw,width={w},height={h},framerate={fps}/1 "
        f"! x264enc tune=zerolatency speed-preset=ultrafast key-int-max={gop} threads=1 "
        "! rtph264pay config-interval=10 pt=96 mtu=1200 "
        f"! udpsink host=127.0.0.1 port={port} sync={str(live).lower()}"
    )
    return subprocess.Popen(
        ["gst-launch-1.0", "-q", *pipeline.split()],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
    )


def gst_rtp_packets(
    *,
    size: tuple[int, int] = (1280, 720),
    fps: int = 30,
    frames: int = 90,
    gop: int = 30,
    timeout_s: float = 60.0,
) -> list[bytes]:
    """GStreamer's rtph264pay output for ``frames`` frames, captured on a loopback socket
    as fast as GStreamer makes it (a loaded machine starves a live pipeline; the
    :class:`PacketPlayer` then sends the packets at the camera's pace)."""
    import socket

    rx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    rx.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4 << 20)
    rx.bind(("127.0.0.1", 0))
    rx.settimeout(0.2)
    proc = gst_rtp_sender(
        rx.getsockname()[1], size=size, fps=fps, frames=frames, gop=gop, live=False
    )
    packets: list[bytes] = []
    deadline = time.monotonic() + timeout_s
    try:
        while time.monotonic() < deadline:
            try:
                packets.append(rx.recv(65536))
            except TimeoutError:
                if proc.poll() is not None:
                    break
    finally:
        if proc.poll() is None:
            proc.kill()
        proc.wait(5)
        rx.close()
    if proc.returncode != 0:
        err = proc.stderr.read().decode() if proc.stderr else ""
        msg = f"gst-launch-1.0 failed ({proc.returncode}): {err.strip()[:300]}"
        raise RuntimeError(msg)
    return packets


class PacketPlayer:
    """Sends captured RTP packets to 127.0.0.1:port, each frame (RTP timestamp) at its
    time on the 90 kHz clock, in a thread; ``done`` is set after the last one."""

    def __init__(self, port: int, packets: list[bytes]) -> None:
        import socket

        self.port, self.packets = port, packets
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sent = 0
        self.done = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    def start(self) -> PacketPlayer:
        self._thread.start()
        return self

    def _run(self) -> None:
        t0, ts0 = time.monotonic(), None
        try:
            for p in self.packets:
                ts = int.from_bytes(p[4:8], "big")
                ts0 = ts if ts0 is None else ts0
                delay = t0 + ((ts - ts0) & 0xFFFFFFFF) / 90_000 - time.monotonic()
                if delay > 0:
                    time.sleep(delay)
                self.sock.sendto(p, ("127.0.0.1", self.port))
                self.sent += 1
        finally:
            self.sock.close()
            self.done.set()

    def join(self, timeout: float) -> None:
        self._thread.join(timeout)
