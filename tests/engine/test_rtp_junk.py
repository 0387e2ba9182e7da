"""Junk on the video port: stray datagrams that look like RTP (another SSRC) or are random
bytes, sent from a real socket on 127.0.0.1 while ffmpeg or the simulator streams.

RFC 3550's probation (``lockctl.video.jitter``): a new SSRC is a sender restart only once
three packets in a row confirm it, so one stray packet restarts nothing, and junk at a
few packets a second costs no frame (campaign 2026-12-23, N4: one stray packet made
``restarts 2``, one a second halved the frame rate, random bytes at 2/s lost the lock).
"""

from __future__ import annotations

import json
import random
import socket
import struct
import subprocess
import sys
import threading
import time

from lockctl.video.rtp_source import RtpH264Source
from tests.support.engine_fakes import free_udp_port
from tests.support.rtp_senders import FfmpegRtpSender


class Junk:
    """Sends ``rate`` junk datagrams a second to 127.0.0.1:``port`` until closed: RTP
    version 2 headers with random SSRC and numbers over an FU-A start (``rtpish``), or
    random bytes (``random``, about a quarter of which parse as RTP)."""

    def __init__(self, port: int, rate: float, kind: str, seed: int = 1) -> None:
        self.port, self.rate, self.kind = port, rate, kind
        self.rng = random.Random(seed)
        self.sent = 0
        self._stop = threading.Event()
        self._sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self._thread = threading.Thread(target=self._run, daemon=True)

    def datagram(self) -> bytes:
        rng = self.rng
        if self.kind == "random":
            return rng.randbytes(rng.randint(1, 1400))
        seq, ts, ssrc = rng.randrange(1 << 16), rng.randrange(1 << 32), rng.randrange(1, 1 << 32)
        head = struct.pack("!BBHII", 0x80, 96, seq, ts, ssrc)
        return head + bytes([0x7C, 0x85]) + rng.randbytes(rng.randint(10, 1200))

    def start(self) -> Junk:
        self._thread.start()
        return self

    def _run(self) -> None:
        while not self._stop.wait(1.0 / self.rate):
            self._sock.sendto(self.datagram(), ("127.0.0.1", self.port))
            self.sent += 1

    def close(self) -> None:
        self._stop.set()
        self._thread.join(2)
        self._sock.close()


def test_rtp_like_junk_at_5_per_second_while_ffmpeg_streams_costs_no_frame() -> None:
    port = free_udp_port()
    src = RtpH264Source(port, host="127.0.0.1")
    src.open()
    sender = FfmpegRtpSender(port, size=(640, 360), frames=60, gop=30)
    junk = Junk(port, 5, "rtpish")
    try:
        sender.start()
        junk.start()
        got = []
        deadline = time.monotonic() + 15
        while time.monotonic() < deadline and not (sender.done.is_set() and len(got) >= 60):
            vf = src.read(0.2)
            if vf is not None:
                got.append(vf)
            elif sender.done.is_set():
                break
    finally:
        junk.close()
        sender.join(2)
        src.close()
    c = src.counters()
    assert junk.sent >= 5, junk.sent
    assert c["restarts"] == 0 and c["stray"] >= 5, c
    assert len(got) == 60 and all(vf.frame_bgr is not None and not vf.damage for vf in got), c
    assert c["lost"] == c["dropped_units"] == c["damaged_units"] == 0, c


def _lock_with_junk(tmp_path, kind: str, rate: float) -> tuple[dict, Junk]:
    mav, video = free_udp_port(), free_udp_port()
    sim = subprocess.Popen(
        [sys.executable, "-m", "lockctl", "sim", "--mavlink", f"udpout:127.0.0.1:{mav}"]
        + ["--video", f"udp://127.0.0.1:{video}", "--duration", "30", "--status-every", "0"],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    junk = Junk(video, rate, kind, seed=7)
    try:
        junk.start()
        lock = subprocess.run(
            [sys.executable, "-m", "lockctl", "lock", "--vehicle", f"udpin:127.0.0.1:{mav}"]
            + ["--video", f"rtp://127.0.0.1:{video}", "--box", "261,182,118,118"]
            + ["--tracker", "mosse", "--duration", "4", "--no-arm", "--json"]
            + ["--out", str(tmp_path)],
            capture_output=True,
            text=True,
            timeout=60,
        )
    finally:
        junk.close()
        sim.terminate()
        sim.wait(10)
    assert lock.returncode == 0, lock.stderr[-2000:]
    return json.loads(lock.stdout), junk


def test_lock_with_rtp_like_junk_at_2_per_second_restarts_nothing(tmp_path) -> None:
    res, junk = _lock_with_junk(tmp_path, "rtpish", 2)
    v = res["video"]
    assert junk.sent >= 6 and v["restarts"] == 0 and v["stray"] >= 6, (junk.sent, v)
    # dropped: only the units before the first keyframe (the stream was joined mid-GOP;
    # the simulator sends an IDR a second, 30 frames); a restart would add a GOP each
    assert v["lost"] == 0 and v["damaged_units"] == 0 and v["dropped_units"] <= 30, v
    assert not res["fail"], res["fail_reason"]


def test_lock_with_random_junk_at_2_per_second_keeps_the_lock(tmp_path) -> None:
    res, junk = _lock_with_junk(tmp_path, "random", 2)
    v = res["video"]
    assert junk.sent >= 6 and v["restarts"] == 0, (junk.sent, v)
    assert v["lost"] == 0 and v["damaged_units"] == 0 and v["dropped_units"] <= 30, v
    assert not res["fail"], res["fail_reason"]
