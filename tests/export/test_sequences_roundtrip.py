"""Round trip: a simulator recording exported as a GOT-10k, OTB or LaSOT dataset and
imported again replays to the same boxes, bit for bit, and the same scores."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from recorder import records as R
from recorder.read.reader import open_recording
from replay import metrics as M
from replay.export.seq_formats import number, read_meta
from tests.support.sequences import (
    boxes,
    files_in,
    frames,
    replay,
    rovlock,
    scene_recording,
    sim_recording,
)

SCORES = (
    "success_auc",
    "precision_20px",
    "median_position_error_px",
    "mean_position_error_px",
    "fail",
    "failures",
)


@pytest.fixture(scope="module")
def original(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    """(the recording, its replay folder: every frame, csrt and kcf, OTB results)."""
    folder = tmp_path_factory.mktemp("sim")
    rec = sim_recording(folder)
    replay([rec], folder / "replay", "otb")
    return rec, folder / "replay"


def _frames_of(rec: Path) -> list[R.FrameRecord]:
    with open_recording(rec) as r:
        return [f for f in r.records(["/camera/image/compressed"]) if isinstance(f, R.FrameRecord)]


@pytest.mark.parametrize("fmt", ["got10k", "otb", "lasot"])
def test_round_trip_same_boxes_and_scores(
    original: tuple[Path, Path], tmp_path: Path, fmt: str
) -> None:
    rec, first = original
    data = tmp_path / "data"
    assert rovlock("export", rec, "--to", fmt, "-o", data) == 0
    assert (data / "list.txt").read_text() == "with-disturb-s-csrt-1\n"
    assert rovlock("import", data, "-o", tmp_path / "imported") == 0
    (imported,) = files_in(tmp_path / "imported")
    assert imported.name == rec.name  # the name travels in meta_info.ini

    # the frames are the recorded JPEG bytes as they are, from the lock frame on
    src, back = _frames_of(rec), _frames_of(imported)
    assert [f.data for f in back] == [f.data for f in src[1:]]
    with open_recording(imported) as r:
        meta = r.metadata
    assert meta["import"]["format"] == fmt and meta["import"]["frames"] == len(back)
    assert meta["import"]["sequence"] == "with-disturb-s-csrt-1"

    second = replay([imported], tmp_path / "replay", "otb")
    summary = replay([rec], tmp_path / "again")  # the original's summary (a fresh read)
    for tracker in ("csrt", "kcf"):
        a, b = frames(first, tracker), frames(tmp_path / "replay", tracker)
        assert len(b) == len(a)  # every frame of the segment after the lock frame
        assert np.array_equal(boxes(a, "truth_"), boxes(b, "truth_"))
        fid, n = M.fidelity(boxes(b), boxes(a))
        assert (fid, n) == (100.0, len(a)), f"{tracker}: boxes differ after the round trip"
        # the toolkit results of both replays are the same files, line for line
        name = "with-disturb-s-csrt-1.txt"
        res = [d / "results" / "OTB2015" / tracker / name for d in (first, tmp_path / "replay")]
        assert res[0].read_text() == res[1].read_text()
    left = summary.set_index("tracker")
    right = second.set_index("tracker")
    for col in SCORES:
        assert left[col].tolist() == pytest.approx(right[col].tolist(), abs=1e-12), col
    assert (right["reference"] == "truth").all()


def test_h264_recording_exports_decoded_frames(tmp_path: Path) -> None:
    """An H.264 recording: every frame decoded in order, written as JPEG, said so."""
    rec = scene_recording(tmp_path, fmt="h264")
    data = tmp_path / "data"
    assert rovlock("export", rec, "--to", "got10k", "-o", data) == 0
    seq = data / "no-disturb-s-kcf-1"
    jpgs = sorted(seq.glob("*.jpg"))
    assert len(jpgs) == 29 and all(p.read_bytes()[:2] == b"\xff\xd8" for p in jpgs)
    meta = read_meta(seq / "meta_info.ini")
    assert meta["frames_source"].startswith("decoded from the recorded H.264")
    assert meta["boxes"].startswith("ground truth")
    assert len((seq / "groundtruth.txt").read_text().splitlines()) == 29


def test_live_boxes_without_truth_say_so(tmp_path: Path) -> None:
    """A pool recording (no truth): the live tracker's boxes, and the words 'NOT ground
    truth' in the metadata; the imported recording keeps that in its session metadata."""
    rec = scene_recording(tmp_path, truth=False)
    data = tmp_path / "data"
    assert rovlock("export", rec, "--to", "otb", "-o", data) == 0
    seq = data / "no-disturb-s-kcf-1"
    meta = read_meta(seq / "meta_info.ini")
    assert meta["boxes"].startswith("NOT ground truth")
    lines = (seq / "groundtruth_rect.txt").read_text().splitlines()
    with open_recording(rec) as r:
        tracks = {t.frame_seq: t for t in r.records(["/lock/track"])}
        (start,) = [e for e in r.records(["/lock/event"]) if e.kind == "lock_start"]
    roi = json.loads(start.detail)["roi"]
    assert lines[0] == ",".join(number(v) for v in roi)  # frame 1: the lock's box
    assert lines[1] == ",".join(number(v) for v in tracks[2].box)  # frame 2: processed live
    assert 3 not in tracks and lines[2] == lines[1]  # frame 3 was skipped live: held
    assert lines[3] == ",".join(number(v) for v in tracks[4].box)
    assert rovlock("import", seq, "-o", tmp_path / "imp") == 0
    (imported,) = files_in(tmp_path / "imp")
    with open_recording(imported) as r:
        said = json.dumps(r.metadata["import"]["meta_info"])
    assert "NOT ground truth" in said


def test_export_refuses_and_leaves_nothing(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    rec = scene_recording(tmp_path)
    taken = tmp_path / "taken"
    taken.mkdir()
    (taken / "x.txt").write_text("someone's\n")
    assert rovlock("export", rec, "--to", "lasot", "-o", taken) == 2
    assert "never written into" in capsys.readouterr().err
    assert files_in(taken) == [taken / "x.txt"]
    assert rovlock("export", rec, "--to", "lasot") == 2  # a dataset folder needs -o
    assert "-o DIR" in capsys.readouterr().err
    part = rec.with_name(rec.name + ".part")
    rec.rename(part)  # a truncated (unfinished) recording
    assert rovlock("export", part, "--to", "got10k", "-o", tmp_path / "d") == 2
    assert "rovlock recover" in capsys.readouterr().err
    assert not (tmp_path / "d").exists() and not (tmp_path / "d.part").exists()


def _two_locks(path: Path, n: int = 24, relock: int = 12) -> Path:
    """Frames with truth and two lock segments (a relock at frame ``relock``), each
    locked on the true box of its first frame, as an operator relocking would."""
    from lockctl.core.control import DEFAULT_GAINS
    from lockctl.core.lock_core import LockCore
    from lockctl.core.lock_records import event
    from lockctl.trackers.factory import create_tracker
    from lockctl.video.frames import encode_jpeg
    from recorder.writer import SessionWriter
    from tests.support import make_recording as mk
    from tests.support.sequences import Scene

    scene = Scene(4, n)
    core = LockCore(tracker="kcf", gains=DEFAULT_GAINS)
    meta = mk.metadata(path.name, create_tracker("kcf"), core, "jpeg")
    with SessionWriter(path, metadata=meta, clock=lambda: mk.T0) as w:
        for i in range(n):
            stamp = mk.T0 + i * mk.FRAME_NS
            w.submit(R.FrameRecord(i, stamp, "jpeg", encode_jpeg(scene.render(i)), 320, 240))
            box = tuple(scene.box(i))
            w.submit(R.TruthRecord(stamp, i, 0, 0, 1, 0, 0, 0, True, box, ""))
            if i in (1, relock):
                detail = {"roi": list(box), "tracker": "kcf", "params": {}, "seeds": {}}
                w.submit(event(stamp, "lock_start", i, **detail, ref_yaw=0.0))
    return path


def test_two_lock_segments_two_sequences_aligned_results(tmp_path: Path) -> None:
    rec = _two_locks(tmp_path / "no-disturb-s-kcf.mcap")
    data = tmp_path / "data"
    assert rovlock("export", rec, "--to", "got10k", "-o", data) == 0
    names = (data / "list.txt").read_text().split()
    assert names == ["no-disturb-s-kcf-1", "no-disturb-s-kcf-2"]
    counts = [len((data / s / "groundtruth.txt").read_text().splitlines()) for s in names]
    assert counts == [11, 12]  # frames 1..11, then 12..23
    replay([rec], tmp_path / "replay", "got10k")
    for s, count in zip(names, counts, strict=True):
        res = tmp_path / "replay/results/GOT-10k/kcf" / s / f"{s}_001.txt"
        lines = res.read_text().splitlines()
        assert len(lines) == count  # line for line with the exported sequence
        assert lines[0] == (data / s / "groundtruth.txt").read_text().splitlines()[0]
    assert rovlock("import", data, "-o", tmp_path / "imp") == 0
    got = [p.name for p in files_in(tmp_path / "imp")]
    assert got == ["no-disturb-s-kcf-r2.mcap", "no-disturb-s-kcf.mcap"]
