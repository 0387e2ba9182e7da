"""Shared helpers of the writer, recovery and crash tests (not a test module).

Also run as a script by test_crash.py: ``python writer_fixtures.py OUT.mcap SECONDS``
records a 30 fps session of generated JPEG frames (with the per-frame records of a
locked session) until killed or SECONDS have passed, printing ``started`` once the
file is open and ``frame N STAMP`` for every frame submitted.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from recorder import records as R
from recorder.writer import SessionWriter
from tests.support.metadata import session_metadata_for


def sample_metadata(name: str = "no-disturb-s-csrt.mcap") -> dict[str, Any]:
    """Session metadata for file ``name``, built by lockctl.metadata (tests.support.metadata)."""
    return session_metadata_for(name, source="tests/support/writer_fixtures.py")


def make_jpeg(seq: int, width: int = 320, height: int = 240, quality: int = 80) -> bytes:
    """A small JPEG whose content depends on seq (a moving square on a gradient)."""
    img = np.zeros((height, width, 3), np.uint8)
    img[:, :, 0] = np.linspace(0, 255, width, dtype=np.uint8)[None, :]
    x = (seq * 5) % (width - 40)
    img[100:140, x : x + 40] = (0, 200, 255)
    cv2.putText(img, str(seq), (10, 30), cv2.FONT_HERSHEY_SIMPLEX, 1, (255, 255, 255), 2)
    ok, buf = cv2.imencode(".jpg", img, [cv2.IMWRITE_JPEG_QUALITY, quality])
    assert ok
    return buf.tobytes()


def frame_records(seq: int, stamp: int, jpeg: bytes, width: int = 320, height: int = 240) -> list:
    """The records of one locked frame: image, imu, track, deviation, command, truth, mavlink."""
    ref = (100.0, 80.0, 60.0, 50.0)
    box = (100.0 + seq % 7, 80.0 - seq % 5, 60.0, 50.0 + seq % 3)
    return [
        R.FrameRecord(seq, stamp, "jpeg", jpeg, width, height),
        R.ImuRecord(stamp - 1000, 0.01, -0.02, 1.5 + seq * 1e-3, 0.0, 0.0, 0.01, seq * 33),
        R.TrackRecord(stamp, seq, "csrt", True, True, "", box, box, 35_000_000),
        R.DeviationRecord(stamp, seq, ref, box, 1.0, -2.0, 0.5, 1.5, 1.4, 0.1, stamp - 1000),
        R.CommandRecord(
            stamp,
            seq,
            10,
            -20,
            510,
            5,
            (0.1, 0.2, 0.3, 0.4),
            (0.0, 0.1, 0.0, 0.0),
            (False, False, True, False),
            "locked",
            False,
        ),
        R.TruthRecord(stamp, seq, 1.0, 2.0, 0.5, 0.0, 0.0, 1.5, True, box, "yaw+"),
        R.MavlinkRecord(stamp, True, "MANUAL_CONTROL", bytes([0xFD, 11, 0, 0, seq % 256]) * 4),
    ]


def session_extras(stamp: int) -> list:
    return [
        R.CameraInfoRecord(stamp, 320, 240, (300.0, 0, 160, 0, 300.0, 120, 0, 0, 1), (0.0,) * 5),
        R.EventRecord(stamp, "lock_start", 0, '{"roi": [100, 80, 60, 50], "tracker": "csrt"}'),
    ]


def _record(out: Path, seconds: float) -> None:
    from recorder.writer import SessionWriter

    writer = SessionWriter(out, metadata=sample_metadata(out.name), config_text="[test]\n")
    writer.open()
    print("started", flush=True)
    t0 = time.time_ns()
    for r in session_extras(t0):
        writer.submit(r)
    jpegs = [make_jpeg(i) for i in range(30)]
    seq = 0
    start = time.monotonic()
    while time.monotonic() - start < seconds:
        stamp = time.time_ns()
        for r in frame_records(seq, stamp, jpegs[seq % 30]):
            assert writer.submit(r)
        print(f"frame {seq} {stamp}", flush=True)
        seq += 1
        time.sleep(max(0.0, start + seq / 30.0 - time.monotonic()))
    writer.finish()
    print("finished", flush=True)


if __name__ == "__main__":
    _record(Path(sys.argv[1]), float(sys.argv[2]))


T0 = 1_700_000_000_000_000_000
DT = 33_333_333


class StepClock:
    """An injected clock: every call one microsecond later."""

    def __init__(self, start: int = T0) -> None:
        self.now = start

    def __call__(self) -> int:
        self.now += 1000
        return self.now


def write_session(folder: Path, frames: int = 40, *, chunk_bytes: int = 64 * 1024) -> tuple:
    path = folder / "no-disturb-s-csrt.mcap"
    submitted: list = []
    with SessionWriter(
        path,
        metadata=sample_metadata(),
        config_text="[lock]\ntracker = 'csrt'\n",
        chunk_bytes=chunk_bytes,
        clock=StepClock(),
    ) as writer:
        for r in session_extras(T0):
            assert writer.submit(r)
            submitted.append(r)
        for seq in range(frames):
            for r in frame_records(seq, T0 + seq * DT, make_jpeg(seq)):
                assert writer.submit(r)
                submitted.append(r)
    return path, submitted
