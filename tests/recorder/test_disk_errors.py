"""Disk full, file limits, the file removed: the error is surfaced, the data up to it survives."""

from __future__ import annotations

import errno
import subprocess
import sys
import textwrap
import threading
import time
from pathlib import Path
from typing import Any

from rosbags.highlevel import AnyReader

from recorder import records as R
from recorder.errors import RecorderError
from recorder.read.reader import open_recording
from recorder.recover import recover
from recorder.writer import SessionWriter
from tests.support.paths import REPO
from tests.support.wait import wait_until
from tests.support.writer_fixtures import (
    DT,
    T0,
    StepClock,
    frame_records,
    make_jpeg,
    sample_metadata,
)


class FullDisk:
    """A real file that refuses to grow past ``limit`` bytes, like a full disk (ENOSPC).

    Like the kernel, it writes what fits, then fails."""

    def __init__(self, path: Path, limit: int) -> None:
        self.f = open(path, "xb")
        self.limit = limit

    def write(self, data: Any) -> int:
        room = self.limit - self.f.tell()
        if len(data) > room:
            self.f.write(bytes(data)[: max(room, 0)])
            self.f.flush()
            raise OSError(errno.ENOSPC, "No space left on device")
        return self.f.write(data)

    def __getattr__(self, name: str) -> Any:
        return getattr(self.f, name)


def test_disk_full_is_surfaced_and_the_part_is_recoverable(tmp_path: Path) -> None:
    errors: list[RecorderError] = []
    w = SessionWriter(
        tmp_path / "no-disturb-s-csrt.mcap",
        metadata=sample_metadata(),
        chunk_bytes=50_000,
        opener=lambda p: FullDisk(p, 400_000),
        on_error=errors.append,
        clock=StepClock(),
    ).open()
    submitted = []
    for seq in range(200):
        if not w.submit(R.FrameRecord(seq, T0 + seq * DT, "jpeg", make_jpeg(seq), 320, 240)):
            break
        submitted.append(seq)
        if seq % 20 == 19:
            wait_until(lambda: w.stats.queued == 0 or w.error is not None, 10, "the queue written")
    wait_until(lambda: w.error is not None, 10, "the writer error")
    assert len(errors) == 1 and errors[0] is w.error
    assert "No space left on device" in str(w.error) and "rovlock recover" in str(w.error)
    assert w.submit(R.EventRecord(T0, "mark", -1)) is False
    try:
        w.finish()
        raise AssertionError("finish() must raise the disk error")
    except RecorderError as exc:
        assert exc is errors[0]
    assert not w.path.exists() and w.part_path.stat().st_size <= 400_000
    report = recover(w.part_path)
    assert not report.complete and report.messages > 0
    with open_recording(report.output) as rec:
        seqs = [f.seq for f in rec.records(["/camera/image/compressed"])]
    assert seqs == submitted[: len(seqs)] and len(seqs) >= 10
    with AnyReader([report.output]) as reader:
        assert sum(1 for _ in reader.messages()) == report.messages


def test_the_file_removed_while_recording_stops_the_writer(tmp_path: Path) -> None:
    errors: list[RecorderError] = []
    w = SessionWriter(
        tmp_path / "no-disturb-s-csrt.mcap",
        metadata=sample_metadata(),
        chunk_seconds=0.05,
        on_error=errors.append,
    ).open()
    stop = threading.Event()
    w.part_path.unlink()

    def feed() -> None:
        seq = 0
        while not stop.is_set() and w.error is None:
            for r in frame_records(seq, T0 + seq * DT, make_jpeg(seq % 5)):
                w.submit(r)
            seq += 1
            time.sleep(0.01)

    t = threading.Thread(target=feed)
    t.start()
    try:
        wait_until(lambda: w.error is not None, 10, "the writer error")
    finally:
        stop.set()
        t.join()
    assert "removed" in str(errors[0])


SCRIPT = textwrap.dedent(
    """
    import resource, signal, sys, time
    from tests.support.writer_fixtures import frame_records, make_jpeg, sample_metadata
    from recorder.writer import SessionWriter
    signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # EFBIG instead of a kill
    resource.setrlimit(resource.RLIMIT_FSIZE, ({limit}, {limit}))
    w = SessionWriter(sys.argv[1], metadata=sample_metadata(), chunk_bytes=40_000).open()
    jpegs = [make_jpeg(i) for i in range(10)]
    deadline = time.monotonic() + 20
    seq = 0
    while w.error is None and time.monotonic() < deadline:
        for r in frame_records(seq, time.time_ns(), jpegs[seq % 10]):
            w.submit(r)
        print("frame", seq, flush=True)
        seq += 1
        time.sleep(0.002)
    print("error", w.error, flush=True)
    try:
        w.finish()
    except Exception as exc:
        print("finish", type(exc).__name__, flush=True)
    """
)


def test_a_real_file_size_limit_efbig_in_a_subprocess(tmp_path: Path) -> None:
    out = tmp_path / "no-disturb-s-csrt.mcap"
    script = SCRIPT.format(limit=300_000)
    proc = subprocess.run(
        [sys.executable, "-c", script, str(out)],
        capture_output=True,
        text=True,
        timeout=60,
        cwd=REPO,
    )
    assert proc.returncode == 0, proc.stderr
    lines = proc.stdout.splitlines()
    assert any(line.startswith("error recording stopped, disk error") for line in lines), lines[-3:]
    assert "File too large" in proc.stdout
    assert lines[-1] == "finish RecorderError"
    part = out.with_name(out.name + ".part")
    assert not out.exists() and part.stat().st_size <= 300_000
    report = recover(part, tmp_path / "salvaged.mcap")
    with open_recording(report.output) as rec:
        tracks = [r.frame_seq for r in rec.records(["/lock/track"])]
    assert tracks == list(range(len(tracks))) and len(tracks) >= 5
