"""What checking every chunk's CRC costs on reading (issue 12).

The reader checks each chunk's CRC-32 of its uncompressed records when it parses the
chunk (``recorder.read.integrity.chunk_records``).  Measured on a 1080p JPEG recording made
by the real writer (``tests/replay/make_recording.py``, MOSSE, every frame tracked), in
this process, interleaved, best of ``repeats``, with the check on and off
(``recorder.read.integrity.CHECK_CRC``, which only this benchmark turns off):

- ``read_*``: ``Recording.raw()`` over every message (reading alone: the worst case, no
  decoding to hide the cost); ``read_cost`` = time(on) / time(off) - 1;
- ``replay_*``: ``replay.runner.run_job`` with ``--pace every`` (reading, JPEG decoding,
  the tracker, the judging, the tables); ``replay_cost`` likewise (target: at most 0.10),
  ``replay_cpu_cost`` the same from CPU time (steadier when other work loads the machine);
- ``crc32_gb_s``: zlib.crc32 alone on the recording's bytes;
- ``write_*``: writing the recording's messages again through the writer's MCAP side
  (``recorder.mcap_out.McapOut``: chunks, indexes, the session metadata with its
  checksum, the summary, to a file, synced) with MCAP's CRCs on (chunks, data section,
  summary; the default) and off (``recorder.mcap_out.WRITE_CRCS``, which only this
  benchmark turns off); ``write_ratio`` = time(on) / time(off).

Run: ``.venv/bin/python perf/perf_crc.py`` (about a minute).
"""

from __future__ import annotations

import json
import sys
import tempfile
import time
import zlib
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests" / "replay"))


def _read(path: Path) -> tuple[float, int]:
    from recorder.read.reader import open_recording

    t0 = time.perf_counter()
    with open_recording(path) as rec:
        n = sum(len(m.data) for m in rec.raw())
    return time.perf_counter() - t0, n


def _replay(path: Path, tracker: str) -> tuple[float, float, dict[str, Any]]:
    from replay.runner import Job, run_job
    from replay.source import _cached

    _cached.cache_clear()  # a cold run: the small topics are read (and checked) again
    t0, c0 = time.perf_counter(), time.process_time()
    res = run_job(Job(str(path), tracker, "every"), read_ahead=0)
    return time.perf_counter() - t0, time.process_time() - c0, res.row


def _write(messages: list[tuple[str, str, int, int, bytes]], meta: dict, out: Path) -> float:
    from recorder import mcap_out
    from recorder.convert import Converter

    out.unlink(missing_ok=True)
    t0 = time.perf_counter()
    with open(out, "wb") as fh:
        w = mcap_out.McapOut(fh, chunk_bytes=4 << 20, converter=Converter())
        w.start(library="perf", metadata=meta, config_text="", now=1)
        for topic, typename, log_time, publish_time, data in messages:
            w.add([(topic, typename, data, publish_time)], log_time, None)
        w.finish({"records": len(messages)})
    return time.perf_counter() - t0


def _write_crc(on: bool, *args: Any) -> float:
    from recorder import mcap_out

    mcap_out.WRITE_CRCS = on
    try:
        return _write(*args)
    finally:
        mcap_out.WRITE_CRCS = True


def _with_crc(on: bool, fn: Any, *args: Any) -> Any:
    from recorder.read import integrity

    integrity.CHECK_CRC = on
    try:
        return fn(*args)
    finally:
        integrity.CHECK_CRC = True


def run(frames: int = 90, repeats: int = 5, tracker: str = "mosse") -> dict:
    import cv2
    from make_recording import make_recording

    cv2.setNumThreads(1)
    with tempfile.TemporaryDirectory() as tmp:
        path = make_recording(
            Path(tmp),
            tracker,
            n=frames,
            skip_every=0,
            width=1920,
            height=1080,
            truth=False,
            chunk_bytes=4 << 20,
        )
        size = path.stat().st_size
        _read(path)
        _replay(path, tracker)  # warm: imports, page cache
        reads: dict[bool, list[float]] = {True: [], False: []}
        walls: dict[bool, list[float]] = {True: [], False: []}
        cpus: dict[bool, list[float]] = {True: [], False: []}
        for _ in range(repeats):  # interleaved, so a change of machine load hits both
            for on in (True, False):
                reads[on].append(_with_crc(on, _read, path)[0])
                wall, cpu, row = _with_crc(on, _replay, path, tracker)
                walls[on].append(wall)
                cpus[on].append(cpu)
                if row["damaged"] or row["processed"] < frames - 3:
                    msg = f"replay processed {row['processed']} frames ({row['note']})"
                    raise RuntimeError(msg)
        from recorder.read.reader import open_recording

        with open_recording(path) as rec:
            meta = dict(rec.metadata)
            msgs = [(m.topic, m.typename, m.log_time, m.publish_time, m.data) for m in rec.raw()]
        writes: dict[bool, list[float]] = {True: [], False: []}
        out = Path(tmp) / "rewrite.mcap"
        for _ in range(repeats):
            for on in (True, False):
                writes[on].append(_write_crc(on, msgs, meta, out))
        data = path.read_bytes()
        t0 = time.perf_counter()
        for _ in range(repeats):
            zlib.crc32(data)
        crc_s = (time.perf_counter() - t0) / repeats
    r_on, r_off = min(reads[True]), min(reads[False])
    w_on, w_off = min(walls[True]), min(walls[False])
    c_on, c_off = min(cpus[True]), min(cpus[False])
    return {
        "recording": f"1920x1080 JPEG, {frames} frames, {size / 1e6:.1f} MB",
        "tracker": tracker,
        "crc32_gb_s": round(size / crc_s / 1e9, 2),
        "read_on_ms": round(r_on * 1e3, 1),
        "read_off_ms": round(r_off * 1e3, 1),
        "read_on_mb_s": round(size / r_on / 1e6),
        "read_cost": round(r_on / r_off - 1, 3),
        "replay_on_s": round(w_on, 3),
        "replay_off_s": round(w_off, 3),
        "replay_fps_on": round(frames / w_on, 1),
        "replay_cost": round(w_on / w_off - 1, 3),
        "replay_cost_target": 0.10,
        "replay_cpu_cost": round(c_on / c_off - 1, 3),
        "write_on_ms": round(min(writes[True]) * 1e3, 1),
        "write_off_ms": round(min(writes[False]) * 1e3, 1),
        "write_ratio": round(min(writes[True]) / min(writes[False]), 3),
    }


if __name__ == "__main__":
    print(json.dumps(run(), indent=1))
