"""RTSP through PyAV's demuxer against a real RTSP server (GStreamer's gst-rtsp-server,
run by Debian's Python as a subprocess): TCP and UDP transport, a server restart in the
middle, and a wrong or unreachable URL as one line within bounded time."""

from __future__ import annotations

import socket
import subprocess
import time
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

from lockctl.errors import LockctlError
from lockctl.video.frames import H264Decoder
from lockctl.video.sources import open_source

SERVER = Path(__file__).parents[1] / "support" / "rtsp_server.py"  # run by GStreamer's Python
PY = "/usr/bin/python3"


def _why_not() -> str:
    probe = (
        subprocess.run(
            [
                PY,
                "-c",
                "import gi; gi.require_version('GstRtspServer', '1.0'); "
                "from gi.repository import GstRtspServer",
            ],
            capture_output=True,
            check=False,
        )
        if Path(PY).exists()
        else None
    )
    if probe is None or probe.returncode != 0:
        return "no GStreamer RTSP server (Debian: python3-gi gir1.2-gst-rtsp-server-1.0)"
    x264 = subprocess.run(["gst-inspect-1.0", "x264enc"], capture_output=True, check=False)
    return "" if x264.returncode == 0 else "no x264enc (Debian: gstreamer1.0-plugins-ugly)"


WHY = _why_not()
pytestmark = pytest.mark.skipif(bool(WHY), reason=WHY or "an RTSP server here")


def free_tcp_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


class Server:
    def __init__(self, port: int) -> None:
        self.port = port
        self.proc: subprocess.Popen[str] | None = None

    def start(self) -> Server:
        self.proc = subprocess.Popen(
            [PY, str(SERVER), str(self.port)],
            stdout=subprocess.PIPE,
            stderr=subprocess.DEVNULL,
            text=True,
        )
        assert self.proc.stdout is not None and self.proc.stdout.readline().strip() == "ready"
        return self

    def stop(self) -> None:
        if self.proc is not None and self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait(5)

    @property
    def url(self) -> str:
        return f"rtsp://127.0.0.1:{self.port}/cam"


@pytest.fixture
def server() -> Iterator[Server]:
    s = Server(free_tcp_port()).start()
    yield s
    s.stop()


def frames(src, n: int, limit_s: float) -> list:
    got, deadline = [], time.monotonic() + limit_s
    while len(got) < n and time.monotonic() < deadline:
        vf = src.read(0.2)
        if vf is not None:
            got.append(vf)
    return got


@pytest.mark.parametrize("transport", ["tcp", "udp"])
def test_rtsp_over_tcp_and_udp_records_h264_packets_that_replay(
    server: Server, transport: str
) -> None:
    src = open_source(f"{server.url}?transport={transport}")
    src.open()
    try:
        got = frames(src, 20, 15)
    finally:
        src.close()
    assert len(got) == 20 and got[0].keyframe and all(vf.fmt == "h264" for vf in got)
    assert src.metadata()["rtsp_transport"] == transport
    dec = H264Decoder()
    for vf in got:
        img = dec.decode(vf.data)
        assert img is not None and np.array_equal(img, vf.frame_bgr)
        assert (vf.width, vf.height) == (320, 240)


def test_a_server_restart_is_reconnected_and_frames_resume_at_a_keyframe(server: Server) -> None:
    src = open_source(server.url)
    src.open()
    try:
        assert len(frames(src, 10, 15)) == 10
        server.stop()
        t_down = time.monotonic()
        while time.monotonic() - t_down < 1.0:  # the break is seen; reconnects are refused
            src.read(0.1)
        server.start()
        after = frames(src, 10, 20)
    finally:
        src.close()
    assert len(after) == 10 and src.reconnects >= 1
    assert after[0].keyframe  # resumed at a keyframe: decodes on its own
    assert H264Decoder().decode(after[0].data) is not None


def test_a_wrong_or_unreachable_url_is_one_line_within_bounded_time(server: Server) -> None:
    for url in (f"rtsp://127.0.0.1:{free_tcp_port()}/cam", f"{server.url}-nope"):
        t0 = time.monotonic()
        with pytest.raises(LockctlError, match="cannot open video") as err:
            open_source(url).open()
        assert time.monotonic() - t0 < 6.0 and "\n" not in str(err.value)
