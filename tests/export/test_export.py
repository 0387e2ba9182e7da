"""rovlock export: round trips through rosbags' readers, ROS 1 definitions, refusals."""

from __future__ import annotations

import json
import shutil
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from rosbags.highlevel import AnyReader
from rosbags.rosbag1 import Reader as Reader1
from rosbags.rosbag2 import Reader as Reader2
from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from ruamel.yaml import YAML

from lockctl.cli.main import main
from recorder.read.reader import open_recording
from recorder.typestore import get_typestore as recording_typestore
from replay.errors import ReplayError
from replay.export.bags import SESSION_TOPIC, TARGETS
from replay.export.targets import export_recording
from tests.support.export_recordings import ALL_TOPICS, write_recording, write_sim_recording

#: MD5 sums of ROS 1 Noetic's own message packages (as `rosmsg md5` prints them)
NOETIC_MD5 = {
    "sensor_msgs/msg/CompressedImage": "8f7a12909da2c9d3332d540a0977563f",
    "sensor_msgs/msg/Imu": "6a62c6daae103f4ff57a132d6f95cec2",
    "sensor_msgs/msg/CameraInfo": "c9a58c1b0b154e0e6da7578cb991d214",
}


@pytest.fixture(scope="module")
def recording(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Every topic of docs/recorder.md's table, both camera topics."""
    return write_recording(tmp_path_factory.mktemp("rec"), frames=40)


@pytest.fixture(scope="module")
def sim_recording(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A simulator session: rendered frames, KCF on their JPEG decode, the vehicle pushed."""
    return write_sim_recording(tmp_path_factory.mktemp("sim"), frames=40)


def source_messages(path: Path) -> list[tuple[str, str, int, bytes]]:
    with open_recording(path) as rec:
        return list(rec.messages())


def plain(msg: Any, *, drop_seq: bool = False) -> Any:
    """A message as nested dicts and lists (numpy arrays as lists) for comparison.

    Field names are lowercased: ROS 1's sensor_msgs/CameraInfo spells D, K, R, P.
    """
    if hasattr(msg, "__dataclass_fields__"):
        out = {}
        for name in msg.__dataclass_fields__:
            if name.startswith("__"):
                continue
            if name == "seq" and drop_seq and type(msg).__name__ == "std_msgs__msg__Header":
                continue
            out[name.lower()] = plain(getattr(msg, name), drop_seq=drop_seq)
        return out
    if isinstance(msg, np.ndarray):
        return msg.tolist()
    if isinstance(msg, list | tuple):
        return [plain(v, drop_seq=drop_seq) for v in msg]
    return msg


@pytest.mark.parametrize("which", ["recording", "sim_recording"])
@pytest.mark.parametrize("target", sorted(TARGETS))
def test_round_trip_equals_the_source_message_for_message(
    which: str, target: str, tmp_path: Path, request: pytest.FixtureRequest
) -> None:
    recording = request.getfixturevalue(which)
    name = "out.bag" if target == "rosbag1" else f"out-{target}"
    res = export_recording(recording, target, tmp_path / name)
    src = source_messages(recording)
    if which == "recording":
        assert {t for t, *_ in src} == ALL_TOPICS
    else:
        assert {t for t, *_ in src} == ALL_TOPICS - {"/camera/video"}
    store = recording_typestore()
    ros1 = TARGETS[target][0] == 1
    got: list[tuple[str, str, int, Any]] = []
    with AnyReader([res.output], default_typestore=get_typestore(Stores.EMPTY)) as reader:
        for conn, stamp, data in reader.messages():
            if conn.topic == SESSION_TOPIC:
                continue
            # decoded with the definitions embedded in the bag (empty default typestore)
            got.append((conn.topic, conn.msgtype, stamp, reader.deserialize(data, conn.msgtype)))
            if ros1:  # the ROS 1 bytes convert back to exactly the recorded CDR
                assert bytes(store.ros1_to_cdr(data, conn.msgtype)) == next(
                    d for t, _, s, d in src if t == conn.topic and s == stamp
                )
    assert len(got) == len(src) == res.messages
    key = lambda m: (m[2], m[0])  # noqa: E731 - log time, then topic
    for (t, ty, s, msg), (st, sty, ss, data) in zip(
        sorted(got, key=key), sorted(src, key=key), strict=True
    ):
        assert (t, ty, s) == (st, sty, ss)
        want = plain(store.deserialize_cdr(data, sty))
        assert plain(msg, drop_seq=ros1) == want


def test_ros1_bag_carries_ros1_definitions_and_md5_sums(recording: Path, tmp_path: Path) -> None:
    out = export_recording(recording, "rosbag1", tmp_path / "x.bag").output
    noetic = get_typestore(Stores.ROS1_NOETIC)
    with Reader1(out) as bag:
        conns = {c.topic: c for c in bag.connections}
        assert set(conns) == ALL_TOPICS | {SESSION_TOPIC}
        for conn in conns.values():
            text = conn.msgdef.data
            assert "std_msgs/Header header" not in text or "uint32 seq" in text
            # rosbags' own MD5 of the definition text the bag carries
            fresh = get_typestore(Stores.ROS1_NOETIC)
            fresh.register(get_types_from_msg(text, conn.msgtype))
            assert fresh.generate_msgdef(conn.msgtype)[1] == conn.digest, conn.topic
            if conn.msgtype in noetic.fielddefs:
                assert conn.digest == noetic.generate_msgdef(conn.msgtype)[1]
        for typename, md5 in NOETIC_MD5.items():
            assert any(c.msgtype == typename and c.digest == md5 for c in conns.values())
        session = next(bag.messages(connections=[conns[SESSION_TOPIC]]))
        meta = json.loads(noetic.deserialize_ros1(session[2], "std_msgs/msg/String").data)
        assert meta["rovlock.session"]["acquisition"]["name"] == recording.name
        assert conns[SESSION_TOPIC].ext.latching == 1


@pytest.mark.parametrize("target", ["rosbag2", "rosbag2-sqlite3"])
def test_ros2_metadata_yaml_is_complete(recording: Path, target: str, tmp_path: Path) -> None:
    out = export_recording(recording, target, tmp_path / "bag").output
    info = YAML(typ="safe").load((out / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    src = source_messages(recording)
    times = [s for _, _, s, _ in src]
    assert info["storage_identifier"] == TARGETS[target][1]
    assert info["message_count"] == len(src)
    assert info["starting_time"]["nanoseconds_since_epoch"] == min(times)
    assert info["duration"]["nanoseconds"] == max(times) - min(times)
    assert all((out / f).is_file() for f in info["relative_file_paths"])
    counts = {t["topic_metadata"]["name"]: t for t in info["topics_with_message_count"]}
    assert set(counts) == ALL_TOPICS
    for topic, entry in counts.items():
        assert entry["message_count"] == sum(1 for t, *_ in src if t == topic)
        assert entry["topic_metadata"]["type_description_hash"].startswith("RIHS01_")
        assert entry["topic_metadata"]["offered_qos_profiles"]
    session = json.loads(info["custom_data"]["rovlock.session"])
    assert session["acquisition"]["name"] == recording.name
    assert "tracker" in info["custom_data"]["rovlock.config"]
    with Reader2(out) as bag:  # rosbags' own reader takes the folder
        assert bag.message_count == len(src)


def test_existing_output_is_never_overwritten(recording: Path, tmp_path: Path) -> None:
    for target in TARGETS:
        out = tmp_path / f"taken-{target}.bag"
        out.write_bytes(b"keep me")
        with pytest.raises(ReplayError, match="never overwritten"):
            export_recording(recording, target, out)
        assert out.read_bytes() == b"keep me"
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(f"taken-{t}.bag" for t in TARGETS)


def test_truncated_recording_is_refused_with_a_pointer_to_recover(
    recording: Path, tmp_path: Path
) -> None:
    cut = tmp_path / "no-disturb-s-csrt.mcap.part"
    data = recording.read_bytes()
    cut.write_bytes(data[: len(data) * 2 // 3])
    footless = tmp_path / "bubble-disturb-s-kcf.mcap"
    footless.write_bytes(data[:-40])
    for bad in (cut, footless):
        with pytest.raises(ReplayError, match=f"rovlock recover {bad}"):
            export_recording(bad, "rosbag1", tmp_path / "out.bag")
    assert not (tmp_path / "out.bag").exists() and not (tmp_path / "out.bag.part").exists()


def test_cli_exports_several_into_a_folder_and_refuses_clashes(
    recording: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    second = tmp_path / "with-disturb-l-kcf.mcap"
    shutil.copy(recording, second)
    out = tmp_path / "bags"
    assert main(["export", str(recording), str(second), "--to", "rosbag1", "-o", str(out)]) == 0
    assert sorted(p.name for p in out.iterdir()) == [
        "no-disturb-s-csrt.bag",
        "with-disturb-l-kcf.bag",
    ]
    assert f"messages on {len(ALL_TOPICS)} topics" in capsys.readouterr().out
    before = {p: p.stat().st_mtime_ns for p in out.iterdir()}
    assert main(["export", str(recording), "--to", "rosbag1", "-o", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "never overwritten" in err
    assert {p: p.stat().st_mtime_ns for p in out.iterdir()} == before


def test_cli_bad_input_is_one_line(
    recording: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    junk = tmp_path / "junk.mcap"
    junk.write_bytes(b"not an mcap file at all")
    for argv in (
        ["export", str(recording), "--to", "rosbag1", "-o", str(tmp_path / "no-suffix")],
        ["export", str(tmp_path / "missing.mcap"), "--to", "rosbag2"],
        ["export", str(junk), "--to", "rosbag2"],
    ):
        assert main(argv) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and "error:" in err and "Traceback" not in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["junk.mcap"]


def test_ros1_md5_sums_match_rosbags_convert(recording: Path, tmp_path: Path) -> None:
    """rosbags' own converter on the same recording gives the same MD5 sums, except for
    sensor_msgs/CameraInfo: it keeps ROS 2's lowercase d/k/r/p names and so an MD5 no ROS 1
    node has, where rovlock uses Noetic's D/K/R/P definition."""
    from rosbags.convert.converter import convert

    theirs = tmp_path / "theirs.bag"
    convert(
        srcs=[recording],
        dst=theirs,
        dst_storage="mcap",
        dst_version=9,
        compress=None,
        compress_mode="file",
        default_typestore=None,
        typestore=None,
        exclude_topics=(),
        include_topics=(),
        exclude_msgtypes=(),
        include_msgtypes=(),
    )
    ours = export_recording(recording, "rosbag1", tmp_path / "ours.bag").output
    with Reader1(theirs) as a, Reader1(ours) as b:
        want = {c.topic: (c.msgtype, c.digest) for c in a.connections}
        got = {c.topic: (c.msgtype, c.digest) for c in b.connections if c.topic != SESSION_TOPIC}
    assert set(got) == set(want) == ALL_TOPICS
    differ = {t for t in got if got[t] != want[t]}
    assert differ == {"/camera/camera_info"}
    assert got["/camera/camera_info"][1] == NOETIC_MD5["sensor_msgs/msg/CameraInfo"]


def test_cli_takes_a_folder_and_refuses_a_truncated_file_before_writing(
    recording: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    folder = tmp_path / "recs"
    folder.mkdir()
    shutil.copy(recording, folder / recording.name)
    data = recording.read_bytes()
    (folder / "bubble-disturb-s-mil.mcap.part").write_bytes(data[: len(data) // 2])
    out = tmp_path / "bags"
    assert main(["export", str(folder), "--to", "rosbag2-sqlite3", "-o", str(out)]) == 0
    assert [p.name for p in out.iterdir()] == ["no-disturb-s-csrt.ros2-sqlite3"]
    capsys.readouterr()
    footless = folder / "with-disturb-s-mosse.mcap"
    footless.write_bytes(data[:-40])
    out2 = tmp_path / "bags2"
    assert main(["export", str(folder), "--to", "rosbag1", "-o", str(out2)]) == 2
    err = capsys.readouterr().err
    assert f"rovlock recover {footless}" in err and err.count("\n") == 1
    assert list(out2.iterdir()) == []  # the good recording was not exported either
