"""Acquisition names: format/parse round trip, rejection with reasons, next free path."""

from __future__ import annotations

import itertools
import re
from pathlib import Path

import pytest

from recorder.errors import RecorderError
from recorder.files import final_path_for, part_path_for
from recorder.naming import (
    DISTURBANCES,
    PART_SUFFIX,
    TRACKERS,
    TRUTH,
    AcquisitionName,
    finished_name,
    format_name,
    next_free_path,
    parse_name,
    recording_stem,
)
from recorder.typestore import schema_text

OBJECTS = ("s", "l", "pipe2", "0", "a" * 32)
REPEATS = (1, 2, 3, 10, 123)


def test_round_trip_every_combination() -> None:
    schema_re = re.compile(schema_text("acquisition-name.regex").strip())
    count = 0
    for dist, obj, trk, rep in itertools.product(
        DISTURBANCES, OBJECTS, (*TRACKERS, TRUTH), REPEATS
    ):
        name = format_name(dist, obj, trk, rep)
        acq = parse_name(name)
        assert acq == AcquisitionName(dist, obj, trk, rep)
        assert acq.filename == name
        assert parse_name(acq.part_filename) == acq
        assert schema_re.fullmatch(name), name
        assert (rep == 1) == ("-r" not in name)
        count += 1
    assert count == 3 * 5 * 8 * 5


def test_paper_names() -> None:
    assert format_name("no", "s", "boosting") == "no-disturb-s-boosting.mcap"
    assert parse_name("bubble-disturb-l-medianflow.mcap").stem == "bubble-disturb-l-medianflow"
    acq = parse_name(Path("/data/with-disturb-s-csrt-r2.mcap"))
    assert (acq.disturbance, acq.object, acq.tracker, acq.repeat) == ("with", "s", "csrt", 2)
    assert acq.experiment == "with-disturb-s-csrt"


def test_truth_only_for_simulator_recordings() -> None:
    assert parse_name("no-disturb-s-truth.mcap").simulated_only
    with pytest.raises(RecorderError, match="simulator recordings only"):
        parse_name("no-disturb-s-truth.mcap", allow_truth=False)
    with pytest.raises(RecorderError, match="simulator recordings only"):
        format_name("no", "s", "truth", allow_truth=False)
    assert not parse_name("no-disturb-s-kcf.mcap", allow_truth=False).simulated_only


@pytest.mark.parametrize(
    ("name", "reason"),
    [
        ("no-disturb-s-csrt", "does not end in .mcap"),
        ("no-disturb-s-csrt.bag", "does not end in .mcap"),
        ("no-disturb-s-csrt.MCAP", "does not end in .mcap"),
        ("nodisturb-s-csrt.mcap", "no '-disturb-'"),
        ("wind-disturb-s-csrt.mcap", "disturbance 'wind'"),
        ("No-disturb-s-csrt.mcap", "disturbance 'No'"),
        ("no-disturb-S-csrt.mcap", "object 'S'"),
        ("no-disturb--csrt.mcap", "object ''"),
        ("no-disturb-my_obj-csrt.mcap", "object 'my_obj'"),
        ("no-disturb-" + "a" * 33 + "-csrt.mcap", "object 'aaaa"),
        ("no-disturb-s.mcap", "needs {object}-{tracker}"),
        ("no-disturb-s-go_turn.mcap", "tracker 'go_turn'"),
        ("no-disturb-s-2turn.mcap", "tracker '2turn'"),
        ("no-disturb-s-CSRT.mcap", "tracker 'CSRT'"),
        ("no-disturb-s-csrt-r1.mcap", "at least 2"),
        ("no-disturb-s-csrt-r0.mcap", "at least 2"),
        ("no-disturb-s-csrt-r02.mcap", "leading 0"),
        ("no-disturb-s-csrt-rx.mcap", "not a repeat"),
        ("no-disturb-s-csrt-2.mcap", "not a repeat"),
        ("no-disturb-s-csrt-r2-x.mcap", "unexpected"),
        ("", "does not end in .mcap"),
        (" no-disturb-s-csrt.mcap", "disturbance"),
    ],
)
def test_bad_names_rejected_with_reason(name: str, reason: str) -> None:
    with pytest.raises(RecorderError) as info:
        parse_name(name)
    text = str(info.value)
    assert "\n" not in text
    assert "is not an acquisition name" in text
    assert reason in text, text


def test_a_plugin_trackers_name_is_a_valid_tracker_part() -> None:
    # lockctl.trackers.registry: lowercase letters and digits, starting with a letter
    acq = parse_name("no-disturb-s-ncc2-r3.mcap", allow_truth=False)
    assert (acq.object, acq.tracker, acq.repeat) == ("s", "ncc2", 3)
    assert format_name("with", "l", "ncc") == "with-disturb-l-ncc.mcap"


@pytest.mark.parametrize(
    ("args", "reason"),
    [
        (("windy", "s", "csrt", 1), "disturbance"),
        (("no", "", "csrt", 1), "object"),
        (("no", "a-b", "csrt", 1), "object"),
        (("no", "s", "go_turn", 1), "tracker"),
        (("no", "s", "n" * 33, 1), "tracker"),
        (("no", "s", "csrt", 0), "repeat"),
        (("no", "s", "csrt", True), "repeat"),
    ],
)
def test_bad_fields_rejected(args: tuple[str, str, str, int], reason: str) -> None:
    with pytest.raises(RecorderError, match=reason):
        AcquisitionName(*args)


def test_next_free_path_first_and_repeats(tmp_path: Path) -> None:
    first = next_free_path(tmp_path, "with", "s", "csrt")
    assert first == tmp_path / "with-disturb-s-csrt.mcap"
    first.write_bytes(b"x")
    second = next_free_path(tmp_path, "with", "s", "csrt")
    assert second.name == "with-disturb-s-csrt-r2.mcap"
    # an unfinished recording (.part) holds its name too
    (tmp_path / "with-disturb-s-csrt-r2.mcap.part").write_bytes(b"x")
    assert next_free_path(tmp_path, "with", "s", "csrt").name == "with-disturb-s-csrt-r3.mcap"
    # other experiments and foreign files do not count
    (tmp_path / "with-disturb-s-kcf-r7.mcap").write_bytes(b"x")
    (tmp_path / "with-disturb-s-csrtx.mcap").write_bytes(b"x")
    (tmp_path / "notes.txt").write_text("x")
    assert next_free_path(tmp_path, "with", "s", "csrt").name == "with-disturb-s-csrt-r3.mcap"
    assert next_free_path(tmp_path, "with", "s", "kcf").name == "with-disturb-s-kcf-r8.mcap"


def test_next_free_path_never_existing(tmp_path: Path) -> None:
    taken: set[str] = set()
    for i in range(40):
        path = next_free_path(tmp_path, "no", "l", "mosse")
        assert not path.exists()
        assert not path.with_name(path.name + ".part").exists()
        assert path.name not in taken
        taken.add(path.name)
        # alternate finished and unfinished files, and a gap
        (path if i % 2 else path.with_name(path.name + ".part")).write_bytes(b"")
        if i == 10:
            (tmp_path / "no-disturb-l-mosse-r30.mcap").write_bytes(b"")
            taken.add("no-disturb-l-mosse-r30.mcap")
    assert "no-disturb-l-mosse-r30.mcap" in taken


def test_next_free_path_does_not_reuse_a_deleted_middle_repeat(tmp_path: Path) -> None:
    for name in ("no-disturb-s-tld.mcap", "no-disturb-s-tld-r3.mcap"):
        (tmp_path / name).write_bytes(b"")
    assert next_free_path(tmp_path, "no", "s", "tld").name == "no-disturb-s-tld-r4.mcap"


def test_next_free_path_bad_folder_and_truth(tmp_path: Path) -> None:
    with pytest.raises(RecorderError, match="does not exist"):
        next_free_path(tmp_path / "nope", "no", "s", "csrt")
    (tmp_path / "file").write_text("x")
    with pytest.raises(RecorderError, match="not a directory"):
        next_free_path(tmp_path / "file", "no", "s", "csrt")
    with pytest.raises(RecorderError, match="simulator recordings only"):
        next_free_path(tmp_path, "no", "s", "truth", allow_truth=False)
    assert next_free_path(tmp_path, "no", "s", "truth").name == "no-disturb-s-truth.mcap"


def test_part_names_are_the_staged_names_of_recordings() -> None:
    """One meaning each: a recording in progress is its finished name staged."""
    acq = AcquisitionName("with", "s", "csrt", 2)
    assert acq.part_filename == "with-disturb-s-csrt-r2.mcap.part" == acq.filename + ".part"
    assert PART_SUFFIX == ".mcap.part"
    assert part_path_for(Path("d") / acq.filename) == Path("d") / acq.part_filename
    assert final_path_for(Path("d") / acq.part_filename) == Path("d") / acq.filename
    assert final_path_for("out.bag.part") == Path("out.bag")
    assert final_path_for("x.mcap") is None and final_path_for(".part") is None
    assert finished_name(acq.part_filename) == acq.filename
    assert finished_name("out.bag.part") == "out.bag.part"  # not a recording: unchanged
    assert recording_stem(acq.part_filename) == recording_stem(acq.filename) == acq.stem
    assert recording_stem("out.bag") is None
