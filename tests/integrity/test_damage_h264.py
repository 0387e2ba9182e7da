"""Replay of an H.264 recording with a damaged chunk: the frames after it that would
decode without their reference frames are left out up to the next keyframe.

Campaign 2026-12-23, N12: after a damaged chunk, 25 P-frames decoded from missing
references were scored (mean difference 4.5 grey levels against the intact decode).
"""

from __future__ import annotations

import json
from pathlib import Path

import pandas as pd
import pytest

from lockctl.cli.main import main
from recorder import records as R
from recorder.h264 import is_keyframe as h264_keyframe
from replay.prefetch import KeyframeGate
from tests.support.damage import chunks, flipped
from tests.support.make_recording import make_recording

IDR = b"\x00\x00\x00\x01\x67xx\x00\x00\x00\x01\x68x\x00\x00\x00\x01\x65slice"
P = b"\x00\x00\x00\x01\x41slice"


def frame(seq: int, data: bytes) -> R.FrameRecord:
    return R.FrameRecord(seq, seq * 1000, "h264", data, 8, 8)


def test_the_gate_leaves_out_p_frames_after_damage_up_to_the_next_keyframe() -> None:
    assert h264_keyframe(IDR) and not h264_keyframe(P) and not h264_keyframe(b"")
    notes: list[str] = []
    gate = KeyframeGate(notes)
    stream = [(IDR, False), (P, False), (P, True), (P, False), (IDR, False), (P, False)]
    kept = [i for i, (d, after) in enumerate(stream) if gate.take(frame(i, d), after)]
    gate.close()
    assert kept == [0, 1, 4, 5] and gate.left_out == 2
    assert notes == [
        "2 H.264 frames after a damaged part left out up to the keyframe at frame 4 "
        "(they would decode without their reference frames)"
    ]
    jpeg = R.FrameRecord(9, 0, "jpeg", b"\xff\xd8", 8, 8)
    assert KeyframeGate(None).take(jpeg, True)  # a JPEG frame stands alone


@pytest.fixture(scope="module")
def h264(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return make_recording(
        tmp_path_factory.mktemp("h264"),
        "kcf",
        n=60,
        fmt="h264",
        name="no-disturb-s-kcf.mcap",
        chunk_bytes=24 * 1024,
    )


def test_replay_scores_no_frame_decoded_without_its_references(
    h264: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    cis = chunks(h264)
    assert len(cis) >= 3
    hit = cis[1]  # libx264's GOP is longer than the recording: no keyframe after it
    bad = flipped(h264, tmp_path / h264.name, hit.chunk_start_offset + hit.chunk_length - 60)
    code = main(
        ["replay", str(bad), "--trackers", "recorded", "--jobs", "1"]
        + ["--out", str(tmp_path / "res"), "--no-progress"]
    )
    _, err = capsys.readouterr()
    assert code == 0, err
    frames = pd.read_parquet(next((tmp_path / "res" / "frames").glob("*.parquet")))
    assert len(frames) > 0
    assert frames["stamp_ns"].max() < hit.message_start_time  # nothing after the damage
    row = json.loads((tmp_path / "res" / "summary.json").read_text())[0]
    assert "H.264 frames after a damaged part left out up to the end" in row["note"], row
    assert "chunk 1 at byte" in row["damaged"]
