"""Test recordings for the export and dataset tests (not a test module).

``write_recording`` writes a finished recording with SessionWriter and the writer
fixtures of tests/recorder, with every topic of docs/recorder.md's recording table present (a few
H.264 frames on /camera/video beside the JPEG frames), a lock start and stop, and an
injected clock so log times are known.
"""

from __future__ import annotations

import json
from pathlib import Path

from recorder import records as R
from recorder.typestore import TOPIC_TYPES
from recorder.writer import SessionWriter
from tests.support.writer_fixtures import (
    frame_records,
    make_jpeg,
    sample_metadata,
    session_extras,
)

T0 = 1_700_000_000_000_000_000
DT = 33_333_333
#: every topic of the recording table of docs/recorder.md
ALL_TOPICS = frozenset(TOPIC_TYPES)


class StepClock:
    """Every call 50 microseconds later."""

    def __init__(self, start: int = T0) -> None:
        self.now = start

    def __call__(self) -> int:
        self.now += 50_000
        return self.now


def write_recording(
    folder: Path,
    name: str = "no-disturb-s-csrt.mcap",
    *,
    frames: int = 40,
    width: int = 320,
    height: int = 240,
    lose_at: int | None = None,
    chunk_bytes: int = 64 * 1024,
) -> Path:
    """A finished recording; ``lose_at``: from that frame on the track reports a failure."""
    path = folder / name
    stem = name.removesuffix(".mcap")
    dist, _, rest = stem.partition("-disturb-")
    obj, tracker = rest.split("-")[:2]
    meta = sample_metadata(name)
    meta["acquisition"].update(disturbance=dist, object=obj, tracker=tracker)
    meta["tracker"]["name"] = tracker
    jpegs = [make_jpeg(i, width, height) for i in range(min(frames, 10))]
    with SessionWriter(
        path,
        metadata=meta,
        config_text="[lock]\ntracker = 'csrt'\n",
        chunk_bytes=chunk_bytes,
        clock=StepClock(),
    ) as writer:
        extras = session_extras(T0)
        extras[0] = extras[0]._replace(width=width, height=height)
        for r in extras:
            assert writer.submit(r)
        for seq in range(frames):
            stamp = T0 + seq * DT
            for r in frame_records(seq, stamp, jpegs[seq % len(jpegs)], width, height):
                if isinstance(r, R.TrackRecord) and lose_at is not None and seq >= lose_at:
                    r = r._replace(tracker_ok=False, ok=False, failure="tracker")
                assert writer.submit(r)
            if seq % 10 == 0:  # a few H.264 frames (Annex B start code + NAL bytes)
                nal = b"\x00\x00\x00\x01\x65" + bytes(range(seq % 200, seq % 200 + 40))
                assert writer.submit(R.FrameRecord(seq, stamp, "h264", nal, width, height))
        end = T0 + frames * DT
        assert writer.submit(R.EventRecord(end, "lock_stop", frames - 1, json.dumps({})))
    return path


def write_sim_recording(
    folder: Path,
    name: str = "with-disturb-s-kcf.mcap",
    *,
    frames: int = 40,
    width: int = 320,
    height: int = 240,
) -> Path:
    """A real simulator session in virtual time: World frames JPEG-encoded, the tracker on
    their decode (LockCore, locked on the true box), the vehicle driven by its commands,
    with attitude, truth, camera info, MAVLink MANUAL_CONTROL frames and the events."""
    import math

    from pymavlink.dialects.v20 import ardupilotmega as mavlink

    from lockctl.core.control import DEFAULT_GAINS
    from lockctl.core.lock_core import CoreFrame, LockCore
    from lockctl.sim.config import SimConfig
    from lockctl.sim.physics import Thrust
    from lockctl.sim.world import World
    from lockctl.video.frames import decode_jpeg, encode_jpeg

    stem = name.removesuffix(".mcap")
    dist, _, rest = stem.partition("-disturb-")
    obj, tracker = rest.split("-")[:2]
    # the first push early, so that a short session has yaw and position errors
    world = World(
        SimConfig(
            object=obj, disturbance=dist, seed=3, width=width, height=height, disturb_start_s=0.2
        )
    )
    core = LockCore(tracker=tracker, gains=DEFAULT_GAINS)
    mav = mavlink.MAVLink(None, srcSystem=255, srcComponent=190)
    meta = sample_metadata(name)
    meta["acquisition"].update(disturbance=dist, object=obj, tracker=tracker)
    meta["tracker"]["name"] = tracker
    fx = width / 2 / math.tan(math.radians(80.0) / 2)
    path = folder / name
    clock = lambda: T0 + world.time_ns  # noqa: E731 - log times follow the virtual time
    with SessionWriter(path, metadata=meta, clock=clock, chunk_bytes=256 * 1024) as w:
        k = (fx, 0.0, width / 2, 0.0, fx, height / 2, 0.0, 0.0, 1.0)
        w.submit(R.CameraInfoRecord(T0, width, height, k))
        for seq in range(frames):
            stamp = T0 + world.time_ns
            roll, pitch, yaw, p, q, r = world.attitude()
            imu = R.ImuRecord(stamp, roll, pitch, yaw, p, q, r, world.time_ns // 1_000_000)
            jpeg = encode_jpeg(world.render())
            frame = CoreFrame(seq, stamp, decode_jpeg(jpeg))
            truth = world.truth()
            if seq == 0:
                out = core.lock(frame, truth.box, imu, stamp)
            else:
                out = core.step(frame, imu, stamp)
            c = out.command
            packet = mav.manual_control_encode(1, c.x, c.y, c.z, c.r, 0).pack(mav)
            recs = [
                imu,
                R.FrameRecord(seq, stamp, "jpeg", jpeg, width, height),
                truth.record(seq)._replace(stamp_ns=stamp),
                *out.records,
                R.MavlinkRecord(stamp, True, "MANUAL_CONTROL", bytes(packet)),
            ]
            for rec in recs:
                assert w.submit(rec)
            thrust = Thrust(c.x / 1000, c.y / 1000, (c.z - 500) / 500, c.r / 1000)
            world.advance_ns(DT, thrust)
        assert w.submit(core.unlock(T0 + world.time_ns, frame_seq=frames - 1).records[0])
    return path
