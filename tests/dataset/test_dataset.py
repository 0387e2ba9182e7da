"""rovlock dataset index / check: manifest, datasheet, and every problem check catches."""

from __future__ import annotations

import csv
import hashlib
import json
import math
import shutil
from pathlib import Path

import pytest

from lockctl.cli.main import main
from recorder.read.reader import open_recording
from replay.dataset.index import DATASHEET_MARK, check_dataset, index_dataset, written_by_rovlock
from replay.errors import ReplayError
from tests.support.export_recordings import ALL_TOPICS, write_recording, write_sim_recording

GOOD = "no-disturb-s-csrt.mcap"
LOST = "with-disturb-l-kcf.mcap"
LOSE_AT = 12


@pytest.fixture(scope="module")
def source(tmp_path_factory: pytest.TempPathFactory) -> Path:
    folder = tmp_path_factory.mktemp("src")
    write_recording(folder, GOOD, frames=30)
    write_recording(folder, LOST, frames=30, lose_at=LOSE_AT)
    return folder


@pytest.fixture
def dataset(source: Path, tmp_path: Path) -> Path:
    folder = tmp_path / "ds"
    shutil.copytree(source, folder)
    index_dataset(folder)
    return folder


def manifest_rows(folder: Path) -> dict[str, dict]:
    data = json.loads((folder / "manifest.json").read_text())
    return {r["file"]: r for r in data["recordings"]}


def test_index_writes_the_manifest_fields(dataset: Path) -> None:
    rows = manifest_rows(dataset)
    assert set(rows) == {GOOD, LOST}
    for name, row in rows.items():
        path = dataset / name
        assert row["sha256"] == hashlib.sha256(path.read_bytes()).hexdigest()
        assert row["bytes"] == path.stat().st_size
        with open_recording(path) as rec:
            assert set(rec.topics) == ALL_TOPICS
            assert row["frames"] == rec.topics["/camera/image/compressed"][1] == 30
            assert row["duration_s"] == pytest.approx((rec.end_ns - rec.start_ns) / 1e9, abs=1e-6)
        assert row["lock_segments"] == 1 and row["simulator"] is True
        assert row["schema_version"] == "1.0"
    good, lost = rows[GOOD], rows[LOST]
    assert (good["disturbance"], good["object"], good["tracker"], good["repeat"]) == (
        "no",
        "s",
        "csrt",
        1,
    )
    # the fixture's deviations are dX = 1, dY = -2, dYaw = 0.1 on every frame
    assert good["median_position_error_px"] == pytest.approx(math.hypot(1.0, -2.0))
    assert good["median_yaw_error_rad"] == pytest.approx(0.1)
    assert good["fail"] is False and good["processed_frames"] == 29  # frames after the init one
    assert lost["fail"] is True and lost["fail_reason"] == "tracker"
    assert lost["first_failed_frame"] == LOSE_AT
    with open(dataset / "manifest.csv", newline="") as f:
        table = {r["file"]: r for r in csv.DictReader(f)}
    assert table[LOST]["fail"] == "True" and table[GOOD]["sha256"] == good["sha256"]


def test_datasheet_explains_the_dataset(dataset: Path) -> None:
    text = (dataset / "README.md").read_text()
    # a Hugging Face dataset card: the YAML header first, rovlock's mark right after it
    header, _, rest = text.removeprefix("---\n").partition("\n---\n")
    assert "license: cc-by-4.0" in header and "pretty_name: ds" in header
    assert rest.startswith(DATASHEET_MARK) and written_by_rovlock(text)
    for needle in (
        "{no|bubble|with}-disturb-{object}-{tracker}[-rN].mcap",
        "AnyReader",
        "Foxglove",
        "ros2 bag",
        "rovlock export",
        "| no-disturb-s |",
        "| with-disturb-l |",
        "**FAIL**",
        "sensor_msgs/msg/CompressedImage",
    ):
        assert needle in text, needle
    for topic in ALL_TOPICS:
        assert f"`{topic}`" in text


def test_clean_dataset_checks_ok(dataset: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert check_dataset(dataset) == ([], 2)
    assert main(["dataset", "check", str(dataset)]) == 0
    assert "no problems" in capsys.readouterr().out


def _rename(folder: Path) -> str:
    (folder / GOOD).rename(folder / "no-disturb-s-csrt-take2.mcap")
    return "no-disturb-s-csrt-take2.mcap: name breaks the acquisition scheme"


def _flip(folder: Path) -> str:
    path = folder / LOST
    data = bytearray(path.read_bytes())
    data[len(data) // 2] ^= 0x01
    path.write_bytes(bytes(data))
    return f"{LOST}: sha256 differs from the manifest"


def _remove(folder: Path) -> str:
    (folder / GOOD).unlink()
    return f"{GOOD}: listed in manifest.json but missing"


def _part(folder: Path) -> str:
    data = (folder / GOOD).read_bytes()
    (folder / "bubble-disturb-s-mil.mcap.part").write_bytes(data[: len(data) // 2])
    return "bubble-disturb-s-mil.mcap.part: leftover .part"


@pytest.mark.parametrize("damage", [_rename, _flip, _remove, _part])
def test_check_catches_each_problem(
    dataset: Path, damage, capsys: pytest.CaptureFixture[str]
) -> None:
    expected = damage(dataset)
    problems, _ = check_dataset(dataset)
    assert any(str(p).startswith(expected) for p in problems), problems
    assert main(["dataset", "check", str(dataset)]) == 1
    out = capsys.readouterr().out
    assert f"PROBLEM {expected}" in out and "problem(s)" in out


def test_check_lists_every_problem_at_once(dataset: Path) -> None:
    expected = [f(dataset) for f in (_flip, _part, _rename)]
    (dataset / "README.md").unlink()
    problems, _ = check_dataset(dataset)
    texts = [str(p) for p in problems]
    for e in expected + [
        f"{GOOD}: listed in manifest.json but missing",
        "README.md: missing",
        "no-disturb-s-csrt-take2.mcap: not listed in manifest.json",
    ]:
        assert any(t.startswith(e) for t in texts), (e, texts)


def test_check_reports_unknown_schema_version_and_bad_files(dataset: Path) -> None:
    import cv2

    from recorder.writer import SessionWriter

    odd = dataset / "bubble-disturb-l-mosse.mcap"
    meta = {
        "schema_version": "7.3",
        "acquisition": {"name": odd.name},
        "software": {"opencv": cv2.__version__},
    }
    with SessionWriter(odd, metadata=meta, validate=False):
        pass
    (dataset / "no-disturb-l-tld.mcap").write_bytes(b"\x89MCAP0\r\n" + b"\0" * 64)
    texts = [str(p) for p in check_dataset(dataset)[0]]
    assert any(t.startswith(f"{odd.name}: schema version '7.3'") for t in texts), texts
    assert any(t.startswith("no-disturb-l-tld.mcap: does not open") for t in texts), texts


def test_index_keeps_a_readme_it_did_not_write(
    source: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    folder = tmp_path / "ds"
    shutil.copytree(source, folder)
    (folder / "README.md").write_text("# our own words\n")
    assert main(["dataset", "index", str(folder)]) == 2
    assert "not written by rovlock" in capsys.readouterr().err
    assert (folder / "README.md").read_text() == "# our own words\n"
    assert not (folder / "manifest.json").exists()
    assert main(["dataset", "index", "--force", str(folder)]) == 0
    assert written_by_rovlock((folder / "README.md").read_text())
    assert main(["dataset", "index", str(folder)]) == 0  # its own datasheet: rewritten


def test_index_refuses_an_incomplete_recording(source: Path, tmp_path: Path) -> None:
    folder = tmp_path / "ds"
    shutil.copytree(source, folder)
    data = (folder / GOOD).read_bytes()
    (folder / GOOD).write_bytes(data[:-100])
    with pytest.raises(ReplayError, match=f"rovlock recover {GOOD}"):
        index_dataset(folder)
    assert not (folder / "manifest.json").exists()


def test_exported_bags_in_the_folder_are_not_recordings(dataset: Path) -> None:
    assert main(["export", str(dataset / GOOD), "--to", "rosbag2"]) == 0
    assert main(["export", str(dataset / GOOD), "--to", "rosbag1"]) == 0
    assert check_dataset(dataset) == ([], 2)


def test_live_result_equals_replay_of_the_recorded_tracker(tmp_path: Path) -> None:
    """On a simulator session, the manifest's FAIL and medians (judged from the recorded
    tracks) equal what rovlock replay gets re-running the recorded tracker on the frames."""
    from replay.runner import Job, run_job

    path = write_sim_recording(tmp_path, "with-disturb-s-kcf.mcap", frames=40)
    index_dataset(tmp_path)
    row = manifest_rows(tmp_path)[path.name]
    replayed = run_job(Job(str(path), "recorded")).row
    assert replayed["fidelity"] == 100.0  # the replay reproduced the live boxes
    assert row["fail"] == replayed["fail"]
    assert row["processed_frames"] == replayed["processed"] == 39
    for key in ("median_position_error_px", "median_yaw_error_rad"):
        assert row[key] == pytest.approx(replayed[key], abs=1e-6)
    assert row["median_yaw_error_rad"] > 0  # the push moved the vehicle
