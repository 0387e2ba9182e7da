"""A real recording SIGKILLed at a random (seeded) moment loses at most about the last second."""

from __future__ import annotations

import random
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from rosbags.highlevel import AnyReader

from recorder.read.reader import open_recording
from recorder.recover import recover
from tests.support.paths import REPO

#: the writer closes a chunk at most chunk_seconds (1 s) after it opened; allow for scheduling
ALLOWED_LOSS_S = 1.0
SLACK_S = 0.35


def _run_and_kill(out: Path, kill_after_s: float) -> tuple[dict[int, int], int]:
    """Start the recording, SIGKILL it ``kill_after_s`` after it started; frames printed."""
    proc = subprocess.Popen(
        [sys.executable, "-m", "tests.support.writer_fixtures", str(out), "60"],
        cwd=REPO,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        assert proc.stdout is not None
        assert proc.stdout.readline().strip() == "started", proc.stderr.read()
        deadline = time.monotonic() + kill_after_s
        submitted: dict[int, int] = {}
        while time.monotonic() < deadline:
            line = proc.stdout.readline()
            if not line:
                break
            _, seq, stamp = line.split()
            submitted[int(seq)] = int(stamp)
        killed_ns = time.time_ns()
        proc.send_signal(signal.SIGKILL)
        proc.wait(10)
        assert proc.returncode == -signal.SIGKILL
        return submitted, killed_ns
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(10)


@pytest.mark.parametrize("seed", [5, 11])
def test_sigkill_then_recover_keeps_all_but_the_last_second(tmp_path: Path, seed: int) -> None:
    kill_after = random.Random(seed).uniform(2.0, 3.5)
    out = tmp_path / "with-disturb-s-csrt.mcap"
    submitted, killed_ns = _run_and_kill(out, kill_after)
    part = out.with_name(out.name + ".part")
    assert not out.exists() and part.exists()
    assert len(submitted) > 30

    with open_recording(part) as rec:  # the reader reads the .part as it is
        assert rec.truncated and rec.metadata["acquisition"]["name"] == out.name
        n_part = rec.topics["/camera/image/compressed"][1]

    report = recover(part)
    assert report.output == out and not report.complete
    with open_recording(out) as rec:
        assert not rec.truncated
        frames = {f.seq: f for f in rec.records(["/camera/image/compressed"])}
        tracks = {t.frame_seq for t in rec.records(["/lock/track"])}
        assert rec.all_metadata["rovlock.recovery"]["source"] == part.name
    assert len(frames) == n_part
    must_have = {
        s for s, stamp in submitted.items() if stamp < killed_ns - 1e9 * (ALLOWED_LOSS_S + SLACK_S)
    }
    assert must_have, "the kill came too early to test anything"
    missing = must_have - set(frames)
    assert not missing, f"{len(missing)} frames older than {ALLOWED_LOSS_S} s lost"
    assert set(frames) == set(range(len(frames)))  # a prefix, no holes
    assert must_have <= tracks
    for seq in must_have:
        assert frames[seq].stamp_ns == submitted[seq]

    with AnyReader([out]) as reader:  # rosbags reads the salvaged file whole
        counts: dict[str, int] = {}
        for conn, _t, raw in reader.messages():
            reader.deserialize(raw, conn.msgtype)
            counts[conn.topic] = counts.get(conn.topic, 0) + 1
    assert counts["/camera/image/compressed"] == len(frames)
    assert sum(counts.values()) == report.messages
