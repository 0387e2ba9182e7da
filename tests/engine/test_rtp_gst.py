"""The issue's BlueOS-like GStreamer sender (x264enc ! rtph264pay) through the seeded relay
into the real Engine with KCF: frames processed, the counters everywhere they are shown,
per-frame damage in the recording, and replay at 100 % fidelity.

GStreamer's packets are captured first and then sent at the camera's pace (by their RTP
timestamps): a live pipeline on a loaded 2-core machine is starved into stalls of its own
(measured: 120 frames of 720p took 9 s at load 18), which is not what is under test."""

from __future__ import annotations

import json
import os
import time

import pytest

from lockctl.engine import Engine, EngineConfig
from lockctl.geometry import Box
from recorder.read.reader import open_recording
from recorder.records import EventRecord, FrameRecord, TrackRecord
from tests.support.engine_fakes import free_udp_port
from tests.support.rtp_relay import Relay
from tests.support.rtp_senders import PacketPlayer, gst_available, gst_rtp_packets
from tests.support.wait import wait_until

GST = gst_available()
pytestmark = pytest.mark.skipif(bool(GST), reason=GST or "gst-launch-1.0 with x264enc here")


def _share(path) -> tuple[float, int, list]:
    """(processed share since the lock, frames since the lock, records) of a recording."""
    with open_recording(path) as rec:
        records = list(rec.records(["/camera/video", "/lock/event", "/lock/track"]))
    tracks = {r.frame_seq for r in records if isinstance(r, TrackRecord)}
    after = [r.seq for r in records if isinstance(r, FrameRecord) and r.seq >= min(tracks)]
    return len(tracks) / len(after), len(after), records


def _session(eng: Engine, player: PacketPlayer) -> None:
    seq = eng.latest_frame()
    player.start()
    wait_until(lambda: eng.latest_frame() not in (None, seq), 8, "a decoded frame")
    eng.start_lock(Box(520.0, 240.0, 240.0, 240.0))
    player.done.wait(20)
    # until the engine has caught up (a loaded machine may be seconds behind the sender)
    last, deadline = -1, time.monotonic() + 15
    while time.monotonic() < deadline and eng.video_counters()["received"] != last:
        last = eng.video_counters()["received"]
        time.sleep(0.5)


def test_gstreamer_720p_through_2pct_loss_and_reordering_is_processed_and_replays(
    fake, tmp_path
) -> None:
    """The same GStreamer packets twice: over a clean link, then through 2 % loss, 2 %
    reordering and 1 % duplicates (the second playback is also a sender restart: the
    numbers start over).  The lossy share must reach 80 % of the clean one (80 % on an
    idle machine); on a machine so loaded that the clean link itself stays under 80 %
    that cannot be judged: a visible skip, after every other check has run."""
    from replay.runner import Job, run_job

    port = free_udp_port()
    relay = Relay(port, seed=11)
    cfg = EngineConfig(
        vehicle=fake.url,
        video=f"rtp://127.0.0.1:{port}",
        out_dir=tmp_path,
        tracker="kcf",
        work_size=(640, 360),
    )
    eng = Engine(cfg)
    frames = 90
    packets = gst_rtp_packets(frames=frames, gop=30)
    try:
        eng.start(link_timeout_s=3)
        _session(eng, PacketPlayer(relay.port, packets))
        eng.stop_lock()
        relay.loss, relay.reorder, relay.duplicate = 0.02, 0.02, 0.01
        _session(eng, PacketPlayer(relay.port, packets))
        snap = eng.snapshot()
        eng.stop_lock()
    finally:
        eng.close()
        relay.close()
    c = snap.video_counters
    assert relay.counts.dropped > 0 and c["lost"] > 0 and c["reordered"] > 0
    assert c["restarts"] == 1
    clean, _, _ = _share(tmp_path / "no-disturb-s-kcf.mcap")
    path = tmp_path / "no-disturb-s-kcf-r2.mcap"
    share, n, records = _share(path)
    print(f"processed clean {clean:.0%}, lossy {share:.0%} of {n} frames; {c}; {relay.counts}")
    assert n >= 30  # at least a GOP locked (a loaded machine locks late)
    with open_recording(path) as rec:
        meta = rec.metadata
    assert meta["video"]["jitter"]["latency_ms"] == 50.0
    assert meta["video"]["damage_policy"] == "conceal" and "lost" in meta["video"]["counters"]
    events = [r for r in records if isinstance(r, EventRecord)]
    damage = [
        json.loads(e.detail) | {"seq": e.frame_seq} for e in events if e.kind == "video_damage"
    ]
    seqs = {r.seq for r in records if isinstance(r, FrameRecord)}
    assert damage and {d["seq"] for d in damage} <= seqs
    assert {d["damage"] for d in damage} <= {"loss", "reference"}
    totals = [json.loads(e.detail) for e in events if e.kind == "video_counters"]
    assert len(totals) == 1 and totals[0]["damaged_units"] >= 1
    row = run_job(Job(str(path), "recorded", "recorded")).row
    assert row["fidelity"] == 100.0 and row["fidelity_frames"] > 0
    if clean < 0.8:
        pytest.skip(
            f"machine too loaded to judge the 80 % share: the clean link processed "
            f"{clean:.0%} (lossy {share:.0%}, load {os.getloadavg()[0]:.0f})"
        )
    # 80 % of what the clean link processed, the same packets minutes apart: on an idle
    # machine (clean 100 %) the 80 %; beside the suite on a 2-core 2.0 GHz machine
    # the clean link itself reached 92 % and the lossy one 75 % (session 6)
    assert share >= 0.8 * clean, (clean, share)
