"""Export speed: ``rovlock export`` against rosbags' own converter on the same recording.

One recording is written (30 fps, 640x480 JPEG q90 frames of noise-textured content, so
~100+ KB a frame, with the per-frame lock topics and a 200 Hz IMU), then converted to
each target by ``replay.export.bags.export_recording`` and by ``rosbags.convert.converter.
convert`` (what the ``rosbags-convert`` command runs), alternating, ``REPEATS`` times;
the fastest run of each is compared (the least disturbed by other load on the machine;
medians are reported too).  ``speed_ratio`` = rosbags' time / rovlock's time (issue 8
asks for at least 0.8).

Run: ``python perf/run.py --only export`` or ``python perf/perf_export.py``.
"""

from __future__ import annotations

import json
import shutil
import statistics
import tempfile
import time
from pathlib import Path

import cv2
import numpy as np

SECONDS = 20
FPS = 30
REPEATS = 5
T0 = 1_700_000_000_000_000_000


def _frames(n: int, width: int = 640, height: int = 480) -> list[bytes]:
    rng = np.random.default_rng(0)
    base = cv2.GaussianBlur(rng.integers(0, 255, (height, width, 3), np.uint8), (5, 5), 0)
    out = []
    for i in range(n):
        img = np.roll(base, i * 3, axis=1)
        ok, buf = cv2.imencode(".jpg", img, [cv2.IMWRITE_JPEG_QUALITY, 90])
        assert ok
        out.append(buf.tobytes())
    return out


def write_recording(folder: Path) -> Path:
    from recorder import records as R
    from recorder.writer import SessionWriter

    path = folder / "no-disturb-s-csrt.mcap"
    meta = {
        "schema_version": "1.0",
        "acquisition": {
            "name": path.name,
            "disturbance": "no",
            "object": "s",
            "tracker": "csrt",
            "repeat": 1,
        },
        "tracker": {"name": "csrt", "params": {}, "seeds": {}},
        "gains": {a: {"kp": 1.0, "ki": 0.1} for a in "xyzr"},
        "software": {"rovlock": "bench", "opencv": cv2.__version__},
    }
    jpegs = _frames(30)
    clock = iter(range(T0, T0 + 10**15, 10_000)).__next__
    ref = (280.0, 200.0, 120.0, 100.0)
    with SessionWriter(
        path, metadata=meta, clock=clock, queue_size=1 << 20, queue_bytes=1 << 34
    ) as w:
        w.submit(R.CameraInfoRecord(T0, 640, 480, (500.0, 0, 320, 0, 500.0, 240, 0, 0, 1)))
        w.submit(R.EventRecord(T0, "lock_start", 0, json.dumps({"roi": list(ref)})))
        for seq in range(SECONDS * FPS):
            stamp = T0 + seq * 33_333_333
            box = (280.0 + seq % 9, 200.0 - seq % 7, 120.0, 100.0)
            for k in range(7):  # IMU at ~200 Hz
                w.submit(R.ImuRecord(stamp + k * 4_761_904, 0.01, 0.0, 1.5, 0, 0, 0.01))
            w.submit(R.FrameRecord(seq, stamp, "jpeg", jpegs[seq % 30], 640, 480))
            w.submit(R.TrackRecord(stamp, seq, "csrt", True, True, "", box, box, 30_000_000))
            w.submit(R.DeviationRecord(stamp, seq, ref, box, 1.0, 2.0, 0.0, 1.5, 1.5, 0.0, stamp))
            w.submit(
                R.CommandRecord(
                    stamp, seq, 0, 10, 500, 0, (0.0,) * 4, (0.0,) * 4, (False,) * 4, "locked", False
                )
            )
            w.submit(R.MavlinkRecord(stamp, True, "MANUAL_CONTROL", bytes(23)))
    return path


def _rosbags_convert(src: Path, dst: Path, target: str) -> None:
    from rosbags.convert.converter import convert

    convert(
        srcs=[src],
        dst=dst,
        dst_storage="sqlite3" if target == "rosbag2-sqlite3" else "mcap",
        dst_version=9,
        compress=None,
        compress_mode="file",
        default_typestore=None,
        typestore=None,
        exclude_topics=(),
        include_topics=(),
        exclude_msgtypes=(),
        include_msgtypes=(),
    )


def run() -> dict:
    from replay.export.bags import TARGETS
    from replay.export.targets import export_recording

    figures: dict[str, object] = {"recording_s": SECONDS, "fps": FPS, "repeats": REPEATS}
    with tempfile.TemporaryDirectory(prefix="rovlock-perf-export-") as tmp:
        folder = Path(tmp)
        src = write_recording(folder)
        size = src.stat().st_size
        figures["recording_mb"] = round(size / 1e6, 1)
        for target in TARGETS:
            suffix = ".bag" if target == "rosbag1" else ""
            ours: list[float] = []
            theirs: list[float] = []
            for i in range(REPEATS + 1):  # the first round warms caches and imports
                a, b = folder / f"ours{i}{suffix}", folder / f"theirs{i}{suffix}"
                t = time.perf_counter()
                export_recording(src, target, a)
                t_ours = time.perf_counter() - t
                t = time.perf_counter()
                _rosbags_convert(src, b, target)
                t_theirs = time.perf_counter() - t
                if i:
                    ours.append(t_ours)
                    theirs.append(t_theirs)
                for p in (a, b):
                    shutil.rmtree(p) if p.is_dir() else p.unlink()
            mo, mt = min(ours), min(theirs)
            figures[target] = {
                "rovlock_s": round(mo, 3),
                "rosbags_convert_s": round(mt, 3),
                "rovlock_median_s": round(statistics.median(ours), 3),
                "rosbags_convert_median_s": round(statistics.median(theirs), 3),
                "rovlock_mb_per_s": round(size / 1e6 / mo, 1),
                "speed_ratio": round(mt / mo, 2),
                "meets_0.8": mt / mo >= 0.8,
            }
    return figures


if __name__ == "__main__":
    print(json.dumps(run(), indent=2))
