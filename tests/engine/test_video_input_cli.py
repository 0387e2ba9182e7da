"""Bad ``--video`` input through the real ``rovlock lock``: one line, exit 2, no traceback.

Campaign 2026-12-23: a port above 65535 (URL or SDP) was an internal error (exit 3,
``OverflowError: bind()``), and an ``.sdp`` that never ends (a link to /dev/zero) was read
whole (9 GB after 6 s).
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from tests.support.engine_fakes import free_udp_port

SDP = (
    "v=0\r\no=- 0 0 IN IP4 127.0.0.1\r\ns=x\r\nc=IN IP4 127.0.0.1\r\nm=video {port} RTP/AVP 96\r\n"
)


def lock(video: str, tmp_path: Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "lockctl", "lock", "--vehicle"]
        + [f"udpin:127.0.0.1:{free_udp_port()}", "--video", video, "--box", "10,10,50,50"]
        + ["--link-timeout", "1", "--out", str(tmp_path / "out")],
        capture_output=True,
        text=True,
        timeout=30,  # the /dev/zero case read gigabytes before the fix: bounded
    )


def one_line_exit_2(p: subprocess.CompletedProcess[str], match: str) -> None:
    lines = p.stderr.strip().splitlines()
    assert p.returncode == 2, p.stderr
    assert len(lines) == 1 and match in lines[0] and "Traceback" not in p.stderr, p.stderr


@pytest.mark.parametrize("port", ["99999", "65536", "0"])
def test_a_video_url_port_outside_1_65535_is_one_line(tmp_path, port: str) -> None:
    one_line_exit_2(lock(f"rtp://0.0.0.0:{port}", tmp_path), f"port {port} must be within")


def test_an_sdp_port_above_65535_is_one_line(tmp_path) -> None:
    sdp = tmp_path / "cam.sdp"
    sdp.write_text(SDP.format(port=99999))
    one_line_exit_2(lock(str(sdp), tmp_path), "SDP m=video port 99999")


def test_an_sdp_that_never_ends_is_refused_after_a_bounded_read(tmp_path) -> None:
    link = tmp_path / "zero.sdp"
    link.symlink_to("/dev/zero")
    one_line_exit_2(lock(str(link), tmp_path), "not an SDP")


def test_an_sdp_fifo_without_a_writer_does_not_hang(tmp_path) -> None:
    fifo = tmp_path / "fifo.sdp"
    os.mkfifo(fifo)
    one_line_exit_2(lock(str(fifo), tmp_path), "SDP has no 'm=video")
