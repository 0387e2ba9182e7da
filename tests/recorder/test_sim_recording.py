"""A session recorded from the simulator's frames; the one rule (replay gives the same boxes)."""

from __future__ import annotations

import cv2
import numpy as np
from rosbags.highlevel import AnyReader

from recorder import records as R
from recorder.read.reader import open_recording
from recorder.writer import SessionWriter
from tests.support.writer_fixtures import StepClock, make_jpeg, sample_metadata

FPS = 30
DT_NS = 1_000_000_000 // FPS
QUALITY = 90


def _encode(bgr: np.ndarray) -> bytes:
    ok, buf = cv2.imencode(".jpg", bgr, [cv2.IMWRITE_JPEG_QUALITY, QUALITY])
    assert ok
    return buf.tobytes()


def _decode(data: bytes) -> np.ndarray:
    return cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_COLOR)


def _tracker() -> object:
    return cv2.legacy.TrackerKCF_create()


def test_simulator_session_read_back_whole(tmp_path) -> None:
    import lockctl.sim.world as world_mod
    from lockctl.sim.config import SimConfig
    from lockctl.sim.physics import Thrust

    cfg = SimConfig(object="s", disturbance="with", seed=3, width=320, height=240)
    world = world_mod.World(cfg)
    path = tmp_path / "with-disturb-s-truth.mcap"
    meta = sample_metadata(path.name)
    meta["acquisition"] |= {"disturbance": "with", "tracker": "truth"}
    meta["tracker"]["name"] = "truth"
    n = 45
    written: list[tuple[bytes, object]] = []
    with SessionWriter(path, metadata=meta, clock=StepClock()) as w:
        for seq in range(n):
            world.step(1.0 / FPS, Thrust(0.0, 0.0, 0.0, 0.0))
            stamp = world.time_ns
            jpeg = _encode(world.render())
            truth = world.truth()
            box = tuple(float(v) for v in truth.box) if truth.box is not None else (0.0,) * 4
            pose = [float(getattr(truth, k)) for k in ("x", "y", "z", "roll", "pitch", "yaw")]
            w.submit(R.FrameRecord(seq, stamp, "jpeg", jpeg, cfg.width, cfg.height))
            w.submit(R.TruthRecord(stamp, seq, *pose, bool(truth.visible), box, truth.phase or ""))
            written.append((jpeg, box))
    with AnyReader([path]) as reader:
        images = [c for c in reader.connections if c.topic == "/camera/image/compressed"]
        truths = [c for c in reader.connections if c.topic == "/sim/truth"]
        got = [reader.deserialize(raw, c.msgtype) for c, _, raw in reader.messages(images)]
        tru = [reader.deserialize(raw, c.msgtype) for c, _, raw in reader.messages(truths)]
    assert [g.data.tobytes() for g in got] == [j for j, _ in written]
    assert [(t.box.x, t.box.y, t.box.w, t.box.h) for t in tru] == [b for _, b in written]
    assert _decode(written[-1][0]).shape == (cfg.height, cfg.width, 3)


def _frames(n: int) -> list[np.ndarray]:
    """The simulator's frames when it is there, else generated ones (a moving square)."""
    try:
        from lockctl.sim.config import SimConfig
        from lockctl.sim.physics import Thrust
        from lockctl.sim.world import World
    except ImportError:
        return [_decode(make_jpeg(i, 320, 240, 95)) for i in range(n)]
    world = World(SimConfig(object="l", disturbance="with", seed=1, width=320, height=240))
    out = []
    for _ in range(n):
        world.step(1.0 / FPS, Thrust(0.1, 0.0, 0.0, 0.05))
        out.append(world.render())
    return out


def test_one_rule_replaying_recorded_frames_gives_the_recorded_boxes(tmp_path) -> None:
    path = tmp_path / "with-disturb-l-kcf.mcap"
    meta = sample_metadata(path.name)
    meta["acquisition"] |= {"disturbance": "with", "object": "l", "tracker": "kcf"}
    meta["tracker"]["name"] = "kcf"
    roi = (120.0, 90.0, 60.0, 50.0)
    live = _tracker()
    boxes = []
    with SessionWriter(path, metadata=meta, clock=StepClock()) as w:
        for seq, raw in enumerate(_frames(40)):
            jpeg = _encode(raw)
            seen = _decode(jpeg)  # the tracker sees the decode of the recorded bytes
            if seq == 0:
                live.init(seen, roi)
                ok, box = True, roi
            else:
                ok, box = live.update(seen)
            box = tuple(float(v) for v in box)
            boxes.append(box)
            w.submit(R.FrameRecord(seq, seq * DT_NS, "jpeg", jpeg, 320, 240))
            w.submit(R.TrackRecord(seq * DT_NS, seq, "kcf", bool(ok), bool(ok), "", box, box, 0))
    with open_recording(path) as rec:
        frames = list(rec.records(["/camera/image/compressed"]))
        tracks = list(rec.records(["/lock/track"]))
    assert [t.box for t in tracks] == boxes
    again = _tracker()
    replayed = []
    for f in frames:
        img = _decode(f.data)
        if f.seq == 0:
            again.init(img, roi)
            replayed.append(roi)
        else:
            replayed.append(tuple(float(v) for v in again.update(img)[1]))
    assert replayed == [t.box for t in tracks]  # bit for bit
    assert len({b[:2] for b in boxes}) > 1  # the target moved: the test could fail
