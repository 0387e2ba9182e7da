"""The issue's BlueOS-like GStreamer sender (x264enc ! rtph264pay) through the seeded relay
into the real Engine with KCF: frames processed, the counters everywhere they are shown,
per-frame damage in the recording, and replay at 100 % fidelity.

GStreamer's packets are captured first and then sent at the camera's pace (by their RTP
timestamps): a live pipeline on a loaded 2-core machine is starved into stalls of its own
(measured: 120 frames of 720p took 9 s at load 18), which is not what is under test."""

from __future__ import annotations

import json
import time

import pytest
from engine_fakes import free_udp_port, wait_for
from rtp_relay import Relay
from rtp_senders import PacketPlayer, gst_available, gst_rtp_packets

from lockctl.engine import Engine, EngineConfig
from lockctl.geometry import Box
from recorder.reader import open_recording
from recorder.records import EventRecord, FrameRecord, TrackRecord

GST = gst_available()
pytestmark = pytest.mark.skipif(bool(GST), reason=GST or "gst-launch-1.0 with x264enc here")


def test_gstreamer_720p_through_2pct_loss_and_reordering_is_processed_and_replays(fake, tmp_path) -> None:  # noqa: ANN001, E501
    from replay.runner import Job, run_job

    port = free_udp_port()
    relay = Relay(port, loss=0.02, reorder=0.02, duplicate=0.01, seed=11)
    cfg = EngineConfig(vehicle=fake.url, video=f"rtp://127.0.0.1:{port}", out_dir=tmp_path,
                       tracker="kcf", work_size=(640, 360))  # fmt: skip
    eng = Engine(cfg)
    frames = 120
    player = PacketPlayer(relay.port, gst_rtp_packets(frames=frames, gop=30))
    try:
        eng.start(link_timeout_s=3)
        player.start()
        wait_for(lambda: eng.latest_frame() is not None, 8, "a decoded frame")
        eng.start_lock(Box(520.0, 240.0, 240.0, 240.0))
        player.done.wait(20)
        time.sleep(0.3)
        snap = eng.snapshot()
        eng.stop_lock()
    finally:
        eng.close()
        player.join(5)
        relay.close()
    c = snap.video_counters
    assert relay.counts.dropped > 0 and c["lost"] > 0 and c["reordered"] > 0
    path = tmp_path / "no-disturb-s-kcf.mcap"
    with open_recording(path) as rec:
        meta = rec.metadata
        records = list(rec.records(["/camera/video", "/lock/event", "/lock/track"]))
    tracks = {r.frame_seq for r in records if isinstance(r, TrackRecord)}
    after = [r.seq for r in records if isinstance(r, FrameRecord) and r.seq >= min(tracks)]
    print(f"processed {len(tracks)} of {len(after)} frames since the lock; {c}; {relay.counts}")
    assert len(tracks) >= 0.8 * len(after) and len(after) >= 0.6 * frames
    assert meta["video"]["jitter"]["latency_ms"] == 50.0
    assert meta["video"]["damage_policy"] == "conceal" and "lost" in meta["video"]["counters"]
    events = [r for r in records if isinstance(r, EventRecord)]
    damage = [json.loads(e.detail) | {"seq": e.frame_seq} for e in events
              if e.kind == "video_damage"]  # fmt: skip
    seqs = {r.seq for r in records if isinstance(r, FrameRecord)}
    assert damage and {d["seq"] for d in damage} <= seqs
    assert {d["damage"] for d in damage} <= {"loss", "reference"}
    totals = [json.loads(e.detail) for e in events if e.kind == "video_counters"]
    assert len(totals) == 1 and totals[0]["damaged_units"] >= 1
    row = run_job(Job(str(path), "recorded", "recorded")).row
    assert row["fidelity"] == 100.0 and row["fidelity_frames"] > 0
