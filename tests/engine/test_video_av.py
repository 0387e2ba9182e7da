"""Compressed files as sources: an H.264 file and an MJPEG file (made here with PyAV) are
recorded with their own packets, byte for byte, and replay decodes them to the same
pictures the tracker saw."""

from __future__ import annotations

import time
from fractions import Fraction
from pathlib import Path

import numpy as np
import pytest

from lockctl.errors import LockctlError
from lockctl.video.av_source import AvSource
from lockctl.video.frames import H264Decoder, VideoFrame, decode_jpeg
from lockctl.video.sources import open_source


def make_clip(path: Path, codec: str, *, frames: int = 30, fps: int = 30, gop: int = 10) -> None:
    import av

    rng = np.random.default_rng(3)
    tex = rng.integers(30, 220, (30, 40, 3), dtype=np.uint8).repeat(8, 0).repeat(8, 1)
    with av.open(str(path), "w") as out:
        st = out.add_stream(codec, rate=fps)
        st.width, st.height = 320, 240
        st.pix_fmt = "yuvj420p" if codec == "mjpeg" else "yuv420p"
        if codec == "libx264":
            st.options = {
                "preset": "ultrafast",
                "tune": "zerolatency",
                "x264-params": f"keyint={gop}:min-keyint={gop}:scenecut=0",
            }
        st.time_base = Fraction(1, fps)
        for i in range(frames):
            img = np.roll(tex, 3 * i, axis=1)
            frame = av.VideoFrame.from_ndarray(img, format="bgr24")
            frame.pts = i
            for p in st.encode(frame):
                out.mux(p)
        for p in st.encode(None):
            out.mux(p)


def demuxed(path: Path) -> list[bytes]:
    """The packets as PyAV's demuxer reads them (Annex B through h264_mp4toannexb where
    the container stores AVCC), the reference the recording is compared with."""
    import av
    from av.bitstream import BitStreamFilterContext

    with av.open(str(path)) as c:
        st = c.streams.video[0]
        avcc = (st.codec_context.extradata or b"")[:1] == b"\x01"
        bsf = BitStreamFilterContext("h264_mp4toannexb", st) if avcc else None
        out = []
        for p in c.demux(st):
            if p.size:
                out += [bytes(q) for q in (bsf.filter(p) if bsf else [p])]
    return out


def read_all(src: AvSource, limit_s: float = 10) -> list[VideoFrame]:
    src.open()
    got, t0 = [], time.monotonic()
    try:
        while not src.ended and time.monotonic() - t0 < limit_s:
            vf = src.read(0.2)
            if vf is not None:
                got.append(vf)
    finally:
        src.close()
    return got


@pytest.mark.parametrize("suffix", [".h264", ".mp4"])
def test_an_h264_file_keeps_its_packets_and_replays_bit_exact(tmp_path: Path, suffix: str) -> None:
    path = tmp_path / f"clip{suffix}"
    make_clip(path, "libx264", frames=30, gop=10)
    src = open_source(str(path))
    assert isinstance(src, AvSource)
    got = read_all(src)
    ref = demuxed(path)
    assert len(got) == len(ref) == 30 and src.codec == "h264"
    for vf, pkt in zip(got, ref, strict=True):
        assert vf.fmt == "h264" and vf.data.endswith(pkt)
        if vf.data != pkt:  # only a keyframe without SPS/PPS in band gets the stream's
            assert vf.keyframe and b"\x00\x00\x00\x01\x67" not in pkt
            assert vf.data.startswith(b"\x00\x00\x00\x01\x67")
    if suffix == ".h264":  # Annex B in the file: byte-identical, every one
        assert [vf.data for vf in got] == ref
    assert sum(vf.keyframe for vf in got) == 3
    dec = H264Decoder()  # replay: a fresh decoder over the recorded bytes
    for vf in got:
        assert np.array_equal(dec.decode(vf.data), vf.frame_bgr)
    late = H264Decoder()  # a recording that starts at the second keyframe decodes alone
    assert late.decode(got[10].data) is not None
    span = (got[-1].arrival_ns - got[0].arrival_ns) / 1e9
    assert 0.8 < span < 3.0  # paced at the file's 30 fps (29 periods = 0.97 s)


def test_an_mjpeg_file_records_the_cameras_own_jpeg_bytes(tmp_path: Path) -> None:
    path = tmp_path / "cam.mkv"
    make_clip(path, "mjpeg", frames=12, fps=50)
    got = read_all(open_source(str(path)))
    ref = demuxed(path)
    assert [vf.data for vf in got] == ref and len(ref) == 12  # not re-encoded
    for vf in got:
        assert vf.fmt == "jpeg" and vf.keyframe and (vf.width, vf.height) == (320, 240)
        assert np.array_equal(vf.frame_bgr, decode_jpeg(vf.data))


def test_an_mjpeg_file_through_the_engine_replays_at_full_fidelity(fake, tmp_path: Path) -> None:
    from lockctl.engine import Engine, EngineConfig
    from lockctl.geometry import Box
    from recorder.read.reader import open_recording
    from recorder.records import FrameRecord
    from replay.runner import Job, run_job
    from tests.support.wait import wait_until

    clip = tmp_path / "cam.avi"
    make_clip(clip, "mjpeg", frames=90, fps=30)
    cfg = EngineConfig(vehicle=fake.url, video=str(clip), out_dir=tmp_path, tracker="kcf")
    eng = Engine(cfg)
    try:
        eng.start(link_timeout_s=3)
        wait_until(lambda: eng.latest_frame() is not None, 5, "a frame")
        eng.start_lock(Box(100.0, 60.0, 100.0, 100.0))
        wait_until(lambda: eng.snapshot().rec_frames > 30, 8, "30 recorded frames")
        eng.stop_lock()
    finally:
        eng.close()
    path = tmp_path / "no-disturb-s-kcf.mcap"
    with open_recording(path) as rec:
        frames = [
            r for r in rec.records(["/camera/image/compressed"]) if isinstance(r, FrameRecord)
        ]
        meta = rec.metadata
    ref = demuxed(clip)
    assert frames and all(f.data == ref[f.seq - 1] for f in frames)  # the file's own bytes
    assert meta["video"]["codec"] == "mjpeg" and meta["video"]["format"] == "jpeg"
    row = run_job(Job(str(path), "recorded", "recorded")).row
    assert row["fidelity"] == 100.0 and row["fidelity_frames"] > 0


def test_a_missing_file_or_a_bad_rtsp_option_is_one_line(tmp_path: Path) -> None:
    with pytest.raises(LockctlError, match="cannot open video"):
        open_source(str(tmp_path / "none.mp4")).open()
    with pytest.raises(LockctlError, match="unknown option 'latency'"):
        open_source("rtsp://127.0.0.1:8554/cam?latency=1")
    with pytest.raises(LockctlError, match="tcp or udp"):
        open_source("rtsp://127.0.0.1:8554/cam?transport=sctp")
