"""``rovlock import`` of sequences made by other tools, and of bad ones.

The foreign sequence: the scene of ``make_recording`` written to an AVI by OpenCV's
``VideoWriter`` (MJPG), read back with ``VideoCapture`` and each frame written by
``cv2.imwrite`` as the numbered JPEG files of a video's frames, with the ground truth
typed as OTB's tab-separated ``groundtruth_rect.txt``.
"""

from __future__ import annotations

import hashlib
from pathlib import Path

import cv2
import pytest

from recorder import records as R
from recorder.read.reader import open_recording
from tests.support.sequences import Scene, files_in, replay, rovlock

N = 24


def _video_sequence(folder: Path, *, suffix: str = ".jpg", layout: str = "otb") -> Path:
    """A sequence from a video: frames written by OpenCV, truth typed by hand (tabs)."""
    scene = Scene(5, N)
    video = folder / "clip.avi"
    writer = cv2.VideoWriter(str(video), cv2.VideoWriter_fourcc(*"MJPG"), 30.0, (320, 240))
    assert writer.isOpened()
    for i in range(N):
        writer.write(scene.render(i))
    writer.release()
    seq = folder / "Diver_1"
    img = seq / "img" if layout == "otb" else seq
    img.mkdir(parents=True)
    cap = cv2.VideoCapture(str(video))
    for i in range(N):
        ok, frame = cap.read()
        assert ok, f"frame {i} of the video did not read back"
        cv2.imwrite(str(img / f"{i + 1:04d}{suffix}"), frame)
    cap.release()
    rows = ["\t".join(str(int(v)) for v in scene.box(i)) for i in range(N)]
    gt = "groundtruth_rect.txt" if layout == "otb" else "groundtruth.txt"
    (seq / gt).write_text("\n".join(rows) + "\n")
    return seq


def test_foreign_otb_sequence_replays_and_scores(
    tmp_path: Path, capsys: pytest.CaptureFixture
) -> None:
    seq = _video_sequence(tmp_path)
    out = tmp_path / "imported"
    assert rovlock("import", seq, "--fps", "25", "-o", out) == 0
    (rec,) = files_in(out)
    assert rec.name == "no-disturb-diver1-imported.mcap"  # the documented import name
    with open_recording(rec) as r:
        meta = r.metadata
        stamps = [f.stamp_ns for f in r.records(["/camera/image/compressed"])]
    gt = (seq / "groundtruth_rect.txt").read_bytes()
    assert meta["import"]["groundtruth_sha256"] == hashlib.sha256(gt).hexdigest()
    assert meta["import"]["format"] == "otb" and meta["import"]["source"] == str(seq.resolve())
    assert stamps[1] - stamps[0] == 40_000_000  # 25 fps
    summary = replay([rec], tmp_path / "replay", "otb").set_index("tracker")
    assert (summary["reference"] == "truth").all()
    assert (summary["frames"] == N - 1).all()  # every frame after the lock's
    assert summary.loc["csrt", "success_auc"] > 0.5  # csrt holds the target on this clip
    assert summary["precision_20px"].notna().all()
    lines = (tmp_path / "replay/results/OTB2015/csrt/Diver_1.txt").read_text().splitlines()
    assert len(lines) == N  # one line a frame of the source sequence
    # no tracker made its boxes: "recorded" is one line naming that, not "unknown tracker"
    capsys.readouterr()
    assert rovlock("replay", rec, "--trackers", "recorded", "--out", tmp_path / "r2") == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "boxes were imported" in err and "--trackers" in err, err
    assert "unknown tracker" not in err and not (tmp_path / "r2").exists(), err


def test_png_sequence_kept_as_png(tmp_path: Path) -> None:
    seq = _video_sequence(tmp_path, suffix=".png", layout="got10k")
    assert rovlock("import", seq, "--format", "got10k", "-o", tmp_path / "out") == 0
    (rec,) = files_in(tmp_path / "out")
    with open_recording(rec) as r:
        got = [f for f in r.records(["/camera/image/compressed"]) if isinstance(f, R.FrameRecord)]
        assert r.metadata["video"]["format"] == "png"
    assert [f.data for f in got] == [p.read_bytes() for p in sorted(seq.glob("*.png"))]
    assert {(f.fmt, f.width, f.height) for f in got} == {("png", 320, 240)}
    summary = replay([rec], tmp_path / "replay")
    assert summary["success_auc"].notna().all()
    # info and the dataset tools read an imported recording like any other
    assert rovlock("info", rec) == 0
    assert rovlock("dataset", "index", tmp_path / "out", "--url", "https://example.org/d") == 0
    assert rovlock("dataset", "check", tmp_path / "out") == 0


def _break(seq: Path, case: str) -> str:
    """Damage a good OTB sequence; the text the one error line must contain."""
    gt = seq / "groundtruth_rect.txt"
    lines = gt.read_text().splitlines()
    img = seq / "img"
    if case == "no images":
        for p in img.iterdir():
            p.unlink()
        return f"{img}: no images"
    if case == "fewer lines":
        gt.write_text("\n".join(lines[:-3]) + "\n")
        return f"{gt}:{N - 3}: {N - 3} lines for {N} frames"
    if case == "more lines":
        gt.write_text("\n".join([*lines, lines[-1]]) + "\n")
        return f"{gt}:{N + 1}: {N + 1} lines for {N} frames"
    if case == "non-numeric":
        lines[6] = "12\tabc\t64\t52"
        gt.write_text("\n".join(lines) + "\n")
        return f"{gt}:7: not a number"
    if case == "negative size":
        lines[9] = "12,30,-64,52"
        gt.write_text("\n".join(lines) + "\n")
        return f"{gt}:10: negative size"
    if case == "mixed sizes":
        cv2.imwrite(
            str(img / "0005.jpg"), cv2.resize(cv2.imread(str(img / "0005.jpg")), (160, 120))
        )
        return f"{img / '0005.jpg'}: 160x120"
    (img / "0011.jpg").write_bytes(b"\xff\xd8 this is not a JPEG")  # unreadable
    return f"{img / '0011.jpg'}: not a readable JPEG or PNG image"


CASES = (
    "no images",
    "fewer lines",
    "more lines",
    "non-numeric",
    "negative size",
    "mixed sizes",
    "unreadable image",
)


@pytest.mark.parametrize("case", CASES)
def test_bad_sequence_one_line_exit_2_nothing_written(
    tmp_path: Path, capsys: pytest.CaptureFixture, case: str
) -> None:
    seq = _video_sequence(tmp_path)
    want = _break(seq, case)
    out = tmp_path / "out"
    capsys.readouterr()
    assert rovlock("import", seq, "-o", out) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err, err
    assert want in err, err
    assert not out.exists(), "nothing may be written for bad input"


def test_existing_recording_never_overwritten(
    tmp_path: Path, capsys: pytest.CaptureFixture
) -> None:
    seq = _video_sequence(tmp_path)
    out = tmp_path / "out"
    assert rovlock("import", seq, "-o", out) == 0
    (rec,) = files_in(out)
    before = rec.read_bytes()
    assert rovlock("import", seq, "-o", out) == 2
    assert "never overwritten" in capsys.readouterr().err
    assert files_in(out) == [rec] and rec.read_bytes() == before
    # two sequences of one import with the same name: repeats, not a clash
    assert rovlock("import", seq, seq, "-o", tmp_path / "two") == 0
    names = [p.name for p in files_in(tmp_path / "two")]
    assert names == ["no-disturb-diver1-imported-r2.mcap", "no-disturb-diver1-imported.mcap"]


def test_not_in_view_rows_and_first_box_only(tmp_path: Path) -> None:
    """NaN and zero-size rows, and GOT-10k's absence.label, say the target is not in
    view; a ground truth of one line (GOT-10k's test set) is the lock's box, no truth."""
    seq = _video_sequence(tmp_path, layout="got10k")
    gt = seq / "groundtruth.txt"
    lines = gt.read_text().splitlines()
    lines[3], lines[4] = "NaN,NaN,NaN,NaN", "0,0,0,0"
    gt.write_text("\n".join(lines) + "\n")
    (seq / "absence.label").write_text("".join("1\n" if i == 5 else "0\n" for i in range(N)))
    assert rovlock("import", seq, "-o", tmp_path / "a") == 0
    (rec,) = files_in(tmp_path / "a")
    with open_recording(rec) as r:
        truth = [t for t in r.records(["/sim/truth"]) if isinstance(t, R.TruthRecord)]
    assert [t.frame_seq for t in truth if not t.visible] == [3, 4, 5]
    gt.write_text(lines[0] + "\n")
    assert rovlock("import", seq, "-o", tmp_path / "b") == 0
    (rec,) = files_in(tmp_path / "b")
    with open_recording(rec) as r:
        assert "/sim/truth" not in r.topics
        assert r.metadata["import"]["truth"].startswith("none")
    summary = replay([rec], tmp_path / "replay")
    assert (summary["frames"] == N - 1).all() and not summary["fail"].any()
