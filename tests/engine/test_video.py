"""Video sources keep the one rule: the frame handed on is the decode of the recorded bytes."""

from __future__ import annotations

import queue
import time

import numpy as np
import pytest

from lockctl.core.tracking import resize_for_tracker
from lockctl.errors import LockctlError
from lockctl.video.frames import H264Decoder, decode_jpeg
from lockctl.video.sources import (
    OpenCvSource,
    RawFrameSource,
    RtpH264Source,
    open_source,
    parse_sdp,
)
from tests.support.engine_fakes import FakeCamera, free_udp_port


def test_rtp_frames_are_the_decode_of_their_recorded_bytes() -> None:
    cam = FakeCamera(fps=60)
    src = open_source(cam.url)
    assert isinstance(src, RtpH264Source)
    src.open()
    cam.start()
    got = []
    try:
        deadline = time.monotonic() + 10
        while len(got) < 80 and time.monotonic() < deadline:
            if len(got) == 20:
                cam.offset = (15, -10)
            vf = src.read(0.2)
            if vf is not None:
                got.append(vf)
    finally:
        cam.close()
        src.close()
    assert len(got) == 80 and src.lost_packets == 0
    first_key = next(i for i, vf in enumerate(got) if vf.keyframe)
    assert b"\x00\x00\x00\x01\x67" in got[first_key].data  # SPS in band: self-contained
    # replay: a fresh decoder fed the recorded bytes from a keyframe gives the same pixels
    dec = H264Decoder()
    for vf in got[first_key:]:
        img = dec.decode(vf.data)
        assert vf.frame_bgr is not None and img is not None
        assert np.array_equal(img, vf.frame_bgr)
        assert (vf.width, vf.height) == (320, 240) and vf.fmt == "h264"
    assert [vf.seq for vf in got] == list(range(1, 81))


def test_raw_frames_are_jpeg_encoded_once_and_decoded() -> None:
    q: queue.Queue = queue.Queue()
    rng = np.random.default_rng(1)
    raw = rng.integers(0, 255, (120, 160, 3), dtype=np.uint8)
    q.put((raw, 123))
    src = RawFrameSource(q)
    vf = src.read(1.0)
    assert vf is not None and vf.fmt == "jpeg" and vf.stamp_ns == 123 and vf.keyframe
    assert np.array_equal(vf.frame_bgr, decode_jpeg(vf.data))
    assert not np.array_equal(vf.frame_bgr, raw)  # lossy: why the tracker must see the decode
    assert src.read(0.01) is None


def test_sdp_and_url_parsing(tmp_path) -> None:
    from lockctl.sim.rtp import RtpStreamer

    port = free_udp_port()
    streamer = RtpStreamer(f"udp://127.0.0.1:{port}", 320, 240, 30.0)
    sdp = tmp_path / "cam.sdp"
    sdp.write_text(streamer.sdp())
    streamer.close()
    got_port, pt, sprop = parse_sdp(sdp.read_text())
    assert (got_port, pt) == (port, 96) and sprop.startswith(b"\x00\x00\x00\x01\x67")
    assert isinstance(open_source(str(sdp)), RtpH264Source)
    assert open_source("rtp://:5600").describe == "rtp://0.0.0.0:5600"
    for bad, match in (
        ("rtp://host:port", "malformed video URL"),
        (str(tmp_path / "none.sdp"), "cannot read SDP"),
    ):
        with pytest.raises(LockctlError, match=match):
            open_source(bad)
    with pytest.raises(LockctlError, match="m=video"):
        parse_sdp("v=0\r\n")
    with pytest.raises(LockctlError, match="cannot open video"):
        OpenCvSource(str(tmp_path / "missing.mp4")).open()


def test_a_busy_port_is_one_clear_error() -> None:
    port = free_udp_port()
    a, b = RtpH264Source(port, host="127.0.0.1"), RtpH264Source(port, host="127.0.0.1")
    a.open()
    try:
        with pytest.raises(LockctlError, match="cannot listen"):
            b.open()
    finally:
        a.close()


def test_working_size_resize_is_deterministic() -> None:
    img = np.random.default_rng(2).integers(0, 255, (480, 640, 3), dtype=np.uint8)
    a, b = resize_for_tracker(img, (320, 240)), resize_for_tracker(img.copy(), (320, 240))
    assert a.shape == (240, 320, 3) and np.array_equal(a, b)
    assert resize_for_tracker(img, None) is img


def test_a_video_file_through_opencv_is_paced_and_jpeg_recorded(tmp_path) -> None:
    """What is not routed to PyAV's demuxer (here by its name) goes through OpenCV: raw
    pixels, JPEG-encoded once (H.264 and MJPEG files: tests/engine/test_video_av.py)."""
    import cv2

    path = tmp_path / "clip.avi"
    out = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), 50.0, (160, 120))
    assert out.isOpened()
    rng = np.random.default_rng(4)
    for _ in range(10):
        out.write(rng.integers(0, 255, (120, 160, 3), dtype=np.uint8))
    out.release()
    path = path.rename(tmp_path / "clip.video")
    src = open_source(str(path))
    assert isinstance(src, OpenCvSource)
    src.open()
    got, t0 = [], time.monotonic()
    while not src.ended and time.monotonic() - t0 < 5:
        vf = src.read(0.5)
        if vf is not None:
            got.append(vf)
    src.close()
    assert len(got) == 10 and [vf.seq for vf in got] == list(range(1, 11))
    for vf in got:
        assert vf.fmt == "jpeg" and np.array_equal(vf.frame_bgr, decode_jpeg(vf.data))
    span = (got[-1].arrival_ns - got[0].arrival_ns) / 1e9
    assert 0.15 < span < 1.0  # paced at the file's 50 fps (9 periods = 0.18 s), not as fast as read
