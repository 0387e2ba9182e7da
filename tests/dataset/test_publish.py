"""Publishing a dataset: croissant.json read by mlcroissant, the Foxglove layout checked
against Foxglove's own layout types, the dataset card, and check on both."""

from __future__ import annotations

import csv
import json
import shutil
from pathlib import Path

import foxglove.layouts as fl
import mlcroissant as mlc
import pytest

from lockctl.cli.main import main
from replay.dataset.croissant import CONFORMS_TO, PublishInfo
from replay.dataset.foxglove_layout import (
    COMMAND_SERIES,
    DEVIATION_SERIES,
    LAYOUT_FILE,
    layout_topics,
)
from replay.dataset.index import check_dataset, index_dataset
from tests.support.make_recording import make_recording

JPEG_NAMES = ("no-disturb-s-kcf.mcap", "no-disturb-s-kcf-r2.mcap", "with-disturb-s-mosse.mcap")


@pytest.fixture(scope="module")
def source(tmp_path_factory: pytest.TempPathFactory) -> Path:
    folder = tmp_path_factory.mktemp("pub-src")
    make_recording(folder, "kcf", n=16, name=JPEG_NAMES[0])
    make_recording(folder, "kcf", n=16, seed=4, name=JPEG_NAMES[1])
    make_recording(folder, "mosse", n=16, disturbance="with", name=JPEG_NAMES[2])
    return folder


@pytest.fixture
def dataset(source: Path, tmp_path: Path) -> Path:
    folder = tmp_path / "pool-locking"
    shutil.copytree(source, folder)
    index_dataset(folder, info=PublishInfo(creator="Test Lab", url="https://example.org/ds"))
    return folder


def _records(folder: Path, record_set: str) -> list[dict]:
    ds = mlc.Dataset(jsonld=str(folder / "croissant.json"))
    out = []
    for rec in ds.records(record_set):
        row = {}
        for key, value in rec.items():
            name = key.split("/", 1)[1]
            row[name] = value.decode() if isinstance(value, bytes) else value
        out.append(row)
    return out


def test_croissant_loads_with_mlcroissant_one_record_per_recording(dataset: Path) -> None:
    issues = mlc.Dataset(jsonld=str(dataset / "croissant.json")).metadata.issues
    assert not issues.errors and not issues.warnings, issues.report()
    doc = json.loads((dataset / "croissant.json").read_text())
    assert doc["conformsTo"] == CONFORMS_TO and doc["@type"] == "sc:Dataset"
    assert doc["creator"] == [{"@type": "sc:Person", "name": "Test Lab"}]
    assert "Benchmarking Online Object Trackers" in doc["citeAs"]
    assert doc["rai:dataCollectionType"] == "Simulation"  # make_recording writes /sim/truth
    assert "3 in rovlock's simulator" in doc["rai:dataCollection"]
    manifest = {
        r["file"]: r for r in json.loads((dataset / "manifest.json").read_text())["recordings"]
    }
    rows = _records(dataset, "recordings")
    assert sorted(r["file"] for r in rows) == sorted(JPEG_NAMES)
    for row in rows:
        want = manifest[row["file"]]
        for col in (
            "acquisition",
            "disturbance",
            "object",
            "tracker",
            "repeat",
            "frames",
            "processed_frames",
            "lock_segments",
            "fail",
            "verdict",
            "tracker_fail",
            "criterion_fail",
            "sha256",
            "bytes",
        ):
            assert row[col] == want[col], (row["file"], col, row[col], want[col])
        assert row["duration_s"] == pytest.approx(want["duration_s"])
    files = {f["contentUrl"]: f for f in doc["distribution"]}
    for name in JPEG_NAMES:
        assert files[name]["sha256"] == manifest[name]["sha256"]
        assert files[name]["encodingFormat"] == "application/x-mcap"


def test_results_of_a_replay_in_the_folder_are_a_record_set(dataset: Path) -> None:
    assert (
        main(["replay", str(dataset), "--trackers", "recorded", "--out", str(dataset / "results")])
        == 0
    )
    index_dataset(dataset, info=PublishInfo(creator="Test Lab", url="https://example.org/ds"))
    with open(dataset / "results" / "summary.csv", newline="") as f:
        summary = list(csv.DictReader(f))
    rows = _records(dataset, "results-results")
    assert len(rows) == len(summary) == 3
    assert sorted(r["recording"] for r in rows) == sorted(s["recording"] for s in summary)
    assert check_dataset(dataset) == ([], 3)


def test_a_changed_file_fails_check_on_the_croissant_checksum(dataset: Path) -> None:
    path = dataset / JPEG_NAMES[1]
    data = bytearray(path.read_bytes())
    data[len(data) // 3] ^= 0x10
    path.write_bytes(bytes(data))
    texts = [str(p) for p in check_dataset(dataset)[0]]
    assert (
        f"{JPEG_NAMES[1]}: sha256 differs from croissant.json: the file changed or is damaged"
        in texts
    )


def test_mlcroissant_refuses_a_manifest_that_no_longer_matches(dataset: Path) -> None:
    manifest = dataset / "manifest.csv"
    manifest.write_text(manifest.read_text().replace("kcf", "mil", 1))
    assert "manifest.csv: sha256 differs from croissant.json: the file changed or is damaged" in [
        str(p) for p in check_dataset(dataset)[0]
    ]
    with pytest.raises(Exception, match="Download"):  # mlcroissant checks the sha256 itself
        _records(dataset, "recordings")


def test_a_stale_croissant_is_flagged(dataset: Path, source: Path) -> None:
    shutil.copy(source / JPEG_NAMES[0], dataset / "no-disturb-s-kcf-r3.mcap")
    texts = [str(p) for p in check_dataset(dataset)[0]]
    assert (
        "no-disturb-s-kcf-r3.mcap: not listed in croissant.json (stale: run rovlock dataset index)"
        in texts
    )
    (dataset / "croissant.json").unlink()
    assert "croissant.json: missing (run rovlock dataset index)" in [
        str(p) for p in check_dataset(dataset)[0]
    ]


def test_index_warns_about_placeholders_and_refuses_bad_choices(
    source: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    folder = tmp_path / "ds"
    shutil.copytree(source, folder)
    assert main(["dataset", "index", str(folder)]) == 0
    out = capsys.readouterr().out
    assert "wrote" in out and "croissant.json" in out and LAYOUT_FILE in out
    for needle in (
        "license left at the default CC-BY-4.0",
        "no creator",
        "url left at the placeholder",
    ):
        assert f"warning: {needle}" in out, needle
    assert (
        main(
            [
                "dataset",
                "index",
                str(folder),
                "--license",
                "CC0-1.0",
                "--creator",
                "Lab",
                "--url",
                "https://example.org/x",
                "--date-published",
                "2026-12-01",
            ]
        )
        == 0
    )
    out = capsys.readouterr().out
    assert "warning" not in out
    doc = json.loads((folder / "croissant.json").read_text())
    assert doc["license"] == "https://creativecommons.org/publicdomain/zero/1.0/"
    assert doc["datePublished"] == "2026-12-01"
    card = (folder / "README.md").read_text()
    assert card.startswith("---\nlicense: cc0-1.0\n")
    for section in (
        "## Dataset summary",
        "## Dataset structure",
        "## How it was made",
        "## How to load it",
        "mlcroissant",
        "make_reader",
        "open_recording",
        "AnyReader",
        "foxglove-layout.json",
        "## Limitations and biases",
        "## License",
        "## Citation",
        "@article{safa_benchmarking_trackers",
    ):
        assert section in card, section
    before = (folder / "croissant.json").read_bytes()
    assert main(["dataset", "index", str(folder), "--url", "ftp://nope"]) == 2
    assert main(["dataset", "index", str(folder), "--date-published", "soon"]) == 2
    err = capsys.readouterr().err
    assert "--url 'ftp://nope' is not an http(s) URL" in err and "is not a date" in err
    assert (folder / "croissant.json").read_bytes() == before


def _foxglove_configs(camera: str) -> tuple[dict, dict, dict]:
    """The same panels built with Foxglove's own layout types (foxglove-sdk)."""

    def plain(model: object) -> dict:
        return json.loads(model.to_json())  # type: ignore[attr-defined]

    image = fl.ImageConfig(
        image_mode=fl.ImageModeConfig(
            image_topic=camera,
            calibration_topic="/camera/camera_info",
            annotations={"/lock/annotations": fl.ImageAnnotationSettings(visible=True)},
        )
    )

    def plot(series: tuple[tuple[str, str], ...]) -> dict:
        return plain(
            fl.PlotConfig(
                paths=[
                    fl.PlotSeries(value=v, label=lab, enabled=True, timestamp_method="receiveTime")
                    for v, lab in series
                ],
                show_legend=True,
                legend_display="floating",
                is_synced=True,
                x_axis_val="timestamp",
            )
        )

    return plain(image), plot(DEVIATION_SERIES), plot(COMMAND_SERIES)


def _h264_dataset(tmp_path: Path) -> Path:
    folder = tmp_path / "h264"
    folder.mkdir()
    make_recording(folder, "kcf", n=12, fmt="h264", name="no-disturb-s-kcf.mcap")
    index_dataset(folder, info=PublishInfo(creator="Lab", url="https://example.org/h"))
    return folder


@pytest.mark.parametrize("kind", ["jpeg", "h264"])
def test_the_layout_shows_the_camera_with_the_boxes(
    kind: str, dataset: Path, tmp_path: Path
) -> None:
    folder = dataset if kind == "jpeg" else _h264_dataset(tmp_path)
    camera = "/camera/image/compressed" if kind == "jpeg" else "/camera/video"
    layout = json.loads((folder / LAYOUT_FILE).read_text())
    assert set(layout) == {"configById", "globalVariables", "userNodes", "playbackConfig", "layout"}
    panels = layout["configById"]
    image = next(c for k, c in panels.items() if k.startswith("Image!"))
    want_image, want_dev, want_cmd = _foxglove_configs(camera)
    assert {k: v for k, v in image.items() if k != "title"} == want_image
    assert {k: v for k, v in panels["Plot!deviation"].items() if k != "title"} == want_dev
    assert {k: v for k, v in panels["Plot!command"].items() if k != "title"} == want_cmd
    topics = layout_topics(layout)
    assert {
        camera,
        "/lock/annotations",
        "/lock/deviation",
        "/lock/command",
        "/lock/event",
        "/sim/truth",
    } <= topics
    # every panel of the binary split tree exists and every panel is placed once
    placed: list[str] = []

    def walk(node: object) -> None:
        if isinstance(node, str):
            placed.append(node)
        else:
            assert isinstance(node, dict) and node["direction"] in ("row", "column")
            walk(node["first"])
            walk(node["second"])

    walk(layout["layout"])
    assert sorted(placed) == sorted(panels)
    assert check_dataset(folder)[0] == []
    layout["configById"] = {k: v for k, v in panels.items() if not k.startswith("Image!")}
    (folder / LAYOUT_FILE).write_text(json.dumps(layout))
    assert any(
        str(p).startswith(f"{LAYOUT_FILE}: shows no {camera}") for p in check_dataset(folder)[0]
    )
