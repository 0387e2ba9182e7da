"""RtpH264Source behind a bad link: ffmpeg's RTP muxer (PyAV) through the seeded relay.

720p, 30 fps, a few seconds each.  What is asserted: the share of frames decoded to a
picture, the counters against what the relay did, decoding after an outage, and that a
fresh decoder fed the bytes the source handed on gives the very same pictures (replay).
"""

from __future__ import annotations

import time

import numpy as np
import pytest

from lockctl.video.frames import H264Decoder, VideoFrame
from lockctl.video.jitter import JitterConfig
from lockctl.video.rtp_source import RtpH264Source
from tests.support.engine_fakes import free_udp_port
from tests.support.rtp_relay import Relay
from tests.support.rtp_senders import FfmpegRtpSender


def receive(src: RtpH264Source, sender: FfmpegRtpSender, *, limit_s: float) -> list[VideoFrame]:
    """Every frame until the sender is done and nothing more came for 0.5 s (a loaded
    machine may be well behind the sender)."""
    got: list[VideoFrame] = []
    deadline = time.monotonic() + limit_s
    quiet = 0.0
    while time.monotonic() < deadline:
        vf = src.read(0.1)
        if vf is not None:
            got.append(vf)
            quiet = 0.0
        elif sender.done.is_set():
            quiet += 0.1
            if quiet >= 0.5:
                break
    return got


def assert_replay_exact(frames: list[VideoFrame]) -> None:
    dec = H264Decoder()
    for vf in frames:
        img = dec.decode(vf.data)
        assert (img is None) == (vf.frame_bgr is None), vf.seq
        if img is not None:
            assert np.array_equal(img, vf.frame_bgr), f"frame {vf.seq} ({vf.damage or 'clean'})"


@pytest.fixture
def link():
    made: list = []

    def make(**kw):
        port = free_udp_port()
        opts = kw.pop("src", {})
        relay = Relay(port, **kw)
        src = RtpH264Source(port, host="127.0.0.1", **opts)
        src.open()
        made.append((relay, src))
        return relay, src

    yield make
    for relay, src in made:
        relay.close()
        src.close()


def test_2pct_loss_and_reordering_at_720p_most_frames_decode_and_replay_is_exact(link) -> None:
    relay, src = link(loss=0.02, reorder=0.02, duplicate=0.01, delay=0.005, seed=3)
    sender = FfmpegRtpSender(relay.port, frames=90, gop=30).start()
    got = receive(src, sender, limit_s=15)
    sender.join(2)
    pictures = [vf for vf in got if vf.frame_bgr is not None]
    assert len(pictures) >= 0.8 * sender.count, (len(pictures), src.counters())
    c, r = src.counters(), relay.counts
    assert r.dropped > 0 and r.reordered > 0 and r.duplicated > 0
    assert c["received"] == r.sent and c["duplicate"] >= r.duplicated
    assert c["reordered"] > 0 and c["damaged_units"] > 0
    # every packet the relay dropped or delayed past the window is lost, nothing else
    # (a drop among the very last packets is never seen as a gap: nothing comes after it)
    assert r.dropped - 3 <= c["lost"] - c["late"] <= r.dropped
    damaged = [vf for vf in got if vf.damage == "loss"]
    assert damaged and all(vf.lost_packets > 0 for vf in damaged)
    assert {vf.damage for vf in got} <= {"", "loss", "reference"}
    assert [vf.seq for vf in got] == list(range(1, len(got) + 1))
    assert_replay_exact(got)


def test_a_clean_link_decodes_every_frame_and_flags_none(link) -> None:
    relay, src = link()
    sender = FfmpegRtpSender(relay.port, size=(640, 360), frames=45, gop=15).start()
    got = receive(src, sender, limit_s=10)
    assert len(got) == 45 and all(vf.frame_bgr is not None and not vf.damage for vf in got)
    c = src.counters()
    assert c["lost"] == c["reordered"] == c["dropped_units"] == c["damaged_units"] == 0
    assert sum(vf.keyframe for vf in got) == 3


@pytest.mark.parametrize("policy", ["conceal", "drop"])
def test_after_a_half_second_outage_decoding_resumes_within_one_gop(link, policy: str) -> None:
    relay, src = link(src={"policy": policy, "jitter": JitterConfig(latency_ms=50)})
    sender = FfmpegRtpSender(relay.port, frames=105, gop=30)
    sent_at: dict[int, float] = {}

    def on_frame(i: int) -> None:
        sent_at[i] = time.monotonic()
        if i == 40:
            relay.cut(0.5)

    sender.on_frame = on_frame
    sender.start()
    got = receive(src, sender, limit_s=20)
    # frames by their index (RTP timestamps step 3000 a frame): the receiver may lag
    ts0 = got[0].rtp_ts
    index = {vf.seq: (vf.rtp_ts - ts0) // 3000 for vf in got}
    decoded = [index[vf.seq] for vf in got if vf.frame_bgr is not None]
    back = min(i for i, t in sent_at.items() if t > sent_at[40] + 0.5)  # the link returns
    assert got[0].keyframe and sum(i < 40 for i in decoded) >= 38, decoded
    resumed = min(i for i in decoded if i >= back)
    assert resumed <= back + sender.gop, (back, resumed)  # within one GOP
    # nothing sent well inside the outage came; the last 2 frames before the link returns
    # may: the relay thread handles a packet some ms after it was sent (seen once: frame 55
    # of back = 56 passed, on an idle machine)
    assert not [i for i in decoded if 41 < i < back - 2]
    assert relay.counts.cut > 20 and src.counters()["lost"] >= relay.counts.cut
    if policy == "drop":
        assert not any(vf.damage == "loss" for vf in got)  # clean pictures or none
    assert_replay_exact(got)
