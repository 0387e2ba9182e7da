"""rovlock export --to rerun: read back with rerun-sdk's own RRD reader."""

from __future__ import annotations

from pathlib import Path

import pytest
from rerun.chunk import RrdReader

from lockctl.cli.main import main
from recorder import records as R
from recorder.h264 import is_keyframe as h264_keyframe
from recorder.read.reader import open_recording
from tests.support.make_recording import make_recording


def _entities(path: Path) -> dict[str, list]:
    """entity path -> the rows of its non-static chunks (each row one logged value)."""
    out: dict[str, list] = {}
    for chunk in RrdReader(path).stream():
        if chunk.is_static:
            continue
        batch = chunk.to_record_batch()
        out.setdefault(chunk.entity_path, []).extend(batch.to_pylist())
    return out


@pytest.mark.parametrize("fmt", ["jpeg", "h264"])
def test_export_to_rerun_has_the_camera_boxes_and_scalars(fmt: str, tmp_path: Path) -> None:
    src = make_recording(tmp_path, "kcf", n=14, fmt=fmt)
    with open_recording(src) as rec:
        frames = [r for r in rec.records() if isinstance(r, R.FrameRecord)]
        devs = [r for r in rec.records() if isinstance(r, R.DeviationRecord)]
        tracks = [r for r in rec.records() if isinstance(r, R.TrackRecord)]
        cmds = [r for r in rec.records() if isinstance(r, R.CommandRecord)]
        truths = [r for r in rec.records() if isinstance(r, R.TruthRecord) and r.visible]
    out = tmp_path / "run.rrd"
    assert main(["export", str(src), "--to", "rerun", "-o", str(out)]) == 0
    ents = _entities(out)
    camera = ents["/camera/image"]
    assert len(camera) == len(frames) == 14
    blob = "EncodedImage:blob" if fmt == "jpeg" else "VideoStream:sample"
    # every frame's bytes, exactly as recorded, in frame order
    assert [bytes(row[blob][0]) for row in camera] == [f.data for f in frames]
    assert [row["frame"] for row in camera] == [f.seq for f in frames]
    if fmt == "h264":
        assert [row["VideoStream:is_keyframe"][0] for row in camera] == [
            h264_keyframe(f.data) for f in frames
        ]
        assert camera[0]["VideoStream:is_keyframe"][0] is True
    ref = ents["/camera/image/reference"]
    tracked = ents["/camera/image/tracked"]
    assert len(ref) == len(devs) > 0 and len(tracked) == len(tracks)
    # a box is logged as centre and half size: back to x, y, w, h
    cx, cy = ref[0]["Boxes2D:centers"][0]
    hw, hh = ref[0]["Boxes2D:half_sizes"][0]
    assert (cx - hw, cy - hh, 2 * hw, 2 * hh) == pytest.approx(devs[0].ref_box, abs=1e-3)
    assert ref[0]["frame"] == devs[0].frame_seq
    assert len(ents["/camera/image/truth"]) == len(truths)
    for axis, attr in (("dx", "dx"), ("dy", "dy"), ("ds", "ds"), ("dyaw", "dyaw")):
        values = [row["Scalars:scalars"][0] for row in ents[f"/lock/{axis}"]]
        assert values == pytest.approx([getattr(d, attr) for d in devs])
    for axis in "xyzr":
        values = [row["Scalars:scalars"][0] for row in ents[f"/command/{axis}"]]
        assert values == [getattr(c, axis) for c in cmds]
    events = [row["TextLog:text"][0] for row in ents["/events"]]
    assert events[0].startswith("lock_start") and any(e.startswith("lock_stop") for e in events)
    assert "/vehicle/yaw" in ents and "/truth/x" in ents


def test_export_to_rerun_refuses_bad_outputs(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    src = make_recording(tmp_path, "mosse", n=6)
    out = tmp_path / "run.rrd"
    out.write_bytes(b"keep me")
    assert main(["export", str(src), "--to", "rerun", "-o", str(out)]) == 2
    assert "exists already" in capsys.readouterr().err and out.read_bytes() == b"keep me"
    assert main(["export", str(src), "--to", "rerun", "-o", str(tmp_path / "run.bag")]) == 2
    assert "must end in .rrd" in capsys.readouterr().err
    assert main(["export", str(src), "--to", "rerun"]) == 0  # beside the source: NAME.rrd
    assert (src.parent / "no-disturb-s-mosse.rrd").is_file()
    assert not list(tmp_path.glob("*.part"))
