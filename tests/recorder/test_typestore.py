"""Every schema/ .msg loads into the rosbags typestore and round-trips through CDR."""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np
import pytest
from rosbags.typesys import get_types_from_msg
from rosbags.typesys import get_typestore as rosbags_typestore
from rosbags.typesys.base import Nodetype
from rosbags.typesys.stores import Stores

from recorder.errors import RecorderError
from recorder.typestore import (
    FOXGLOVE_TYPES,
    ROVLOCK_TYPES,
    SCHEMA_VERSION,
    TOPIC_TYPES,
    get_typestore,
    iter_msg_texts,
    msgdef,
    schema_text,
)

NUMPY = {
    "bool": np.bool_,
    "int8": np.int8,
    "uint8": np.uint8,
    "byte": np.uint8,
    "char": np.uint8,
    "int16": np.int16,
    "uint16": np.uint16,
    "int32": np.int32,
    "uint32": np.uint32,
    "int64": np.int64,
    "uint64": np.uint64,
    "float32": np.float32,
    "float64": np.float64,
}


def _base_value(kind: str, k: int) -> Any:
    if kind == "string":
        return f"text-{k}-ü"
    if kind == "bool":
        return k % 2 == 1
    if kind.startswith("float"):
        return 0.25 + k
    return 1 + k % 100


def sample(store: Any, typename: str, k: int = 1) -> Any:
    """A message of ``typename`` with every field set to a non-default value."""
    values = {}
    for i, (name, desc) in enumerate(store.fielddefs[typename][1]):
        kk = k + i
        node, arg = desc
        if node == Nodetype.BASE:
            values[name] = _base_value(arg[0], kk)
        elif node == Nodetype.NAME:
            values[name] = sample(store, arg, kk)
        else:
            (subnode, subarg), count = arg
            n = count or 3
            if subnode == Nodetype.BASE and subarg[0] != "string":
                values[name] = np.array(
                    [_base_value(subarg[0], kk + j) for j in range(n)], dtype=NUMPY[subarg[0]]
                )
            elif subnode == Nodetype.BASE:
                values[name] = [_base_value("string", kk + j) for j in range(n)]
            else:
                values[name] = [sample(store, subarg, kk + j) for j in range(n)]
    return store.types[typename](**values)


def assert_same(a: Any, b: Any) -> None:
    if dataclasses.is_dataclass(a):
        assert type(a).__name__ == type(b).__name__
        for field in dataclasses.fields(a):
            assert_same(getattr(a, field.name), getattr(b, field.name))
    elif isinstance(a, np.ndarray):
        np.testing.assert_array_equal(a, b)
        assert a.dtype == b.dtype
    elif isinstance(a, list):
        assert len(a) == len(b)
        for x, y in zip(a, b, strict=True):
            assert_same(x, y)
    else:
        assert a == b


ALL_TYPES = FOXGLOVE_TYPES + ROVLOCK_TYPES + tuple(sorted(set(TOPIC_TYPES.values())))


@pytest.mark.parametrize("typename", ALL_TYPES)
def test_cdr_round_trip(typename: str) -> None:
    store = get_typestore()
    msg = sample(store, typename)
    raw = store.serialize_cdr(msg, typename)
    assert_same(msg, store.deserialize_cdr(raw, typename))


@pytest.mark.parametrize("typename", ALL_TYPES)
def test_msgdef_reparses_to_the_same_type(typename: str) -> None:
    """The embedded schema text alone gives a reader the same type (what AnyReader does)."""
    text = msgdef(typename)
    fresh = rosbags_typestore(Stores.EMPTY)
    fresh.register(get_types_from_msg(text, typename))
    store = get_typestore()
    assert fresh.fielddefs[typename] == store.fielddefs[typename]
    msg = sample(store, typename)
    raw = bytes(store.serialize_cdr(msg, typename))
    assert_same(
        msg,
        store.deserialize_cdr(
            bytes(fresh.serialize_cdr(fresh.deserialize_cdr(raw, typename), typename)), typename
        ),
    )


@pytest.mark.parametrize(("typename", "text"), list(iter_msg_texts()))
def test_msg_file_names_its_type_on_its_first_line(typename: str, text: str) -> None:
    assert text.splitlines()[0] == f"# {typename}"


def test_rovlock_types_carry_a_header_first() -> None:
    store = get_typestore()
    for typename in ROVLOCK_TYPES:
        if typename == "rovlock_msgs/msg/Box":
            continue
        fields = store.fielddefs[typename][1]
        assert fields[0] == ("header", (Nodetype.NAME, "std_msgs/msg/Header")), typename


def test_frame_seq_types() -> None:
    store = get_typestore()
    kinds = {t: dict(store.fielddefs[t][1]).get("frame_seq") for t in ROVLOCK_TYPES}
    for t in ("Track", "Deviation", "SimTruth"):
        assert kinds[f"rovlock_msgs/msg/{t}"] == (Nodetype.BASE, ("uint64", 0))
    for t in ("Command", "Event"):  # -1: not tied to a frame
        assert kinds[f"rovlock_msgs/msg/{t}"] == (Nodetype.BASE, ("int64", 0))


FOXGLOVE_FIELDS = {
    "foxglove_msgs/msg/ImageAnnotations": [
        ("circles", "foxglove_msgs/msg/CircleAnnotation[]"),
        ("points", "foxglove_msgs/msg/PointsAnnotation[]"),
        ("texts", "foxglove_msgs/msg/TextAnnotation[]"),
    ],
    "foxglove_msgs/msg/CompressedVideo": [
        ("timestamp", "builtin_interfaces/msg/Time"),
        ("frame_id", "string"),
        ("data", "uint8[]"),
        ("format", "string"),
    ],
    "foxglove_msgs/msg/PointsAnnotation": [
        ("timestamp", "builtin_interfaces/msg/Time"),
        ("type", "uint8"),
        ("points", "foxglove_msgs/msg/Point2[]"),
        ("outline_color", "foxglove_msgs/msg/Color"),
        ("outline_colors", "foxglove_msgs/msg/Color[]"),
        ("fill_color", "foxglove_msgs/msg/Color"),
        ("thickness", "float64"),
    ],
    "foxglove_msgs/msg/CircleAnnotation": [
        ("timestamp", "builtin_interfaces/msg/Time"),
        ("position", "foxglove_msgs/msg/Point2"),
        ("diameter", "float64"),
        ("thickness", "float64"),
        ("fill_color", "foxglove_msgs/msg/Color"),
        ("outline_color", "foxglove_msgs/msg/Color"),
    ],
    "foxglove_msgs/msg/TextAnnotation": [
        ("timestamp", "builtin_interfaces/msg/Time"),
        ("position", "foxglove_msgs/msg/Point2"),
        ("text", "string"),
        ("font_size", "float64"),
        ("text_color", "foxglove_msgs/msg/Color"),
        ("background_color", "foxglove_msgs/msg/Color"),
    ],
    "foxglove_msgs/msg/Point2": [("x", "float64"), ("y", "float64")],
    "foxglove_msgs/msg/Color": [
        ("r", "float64"),
        ("g", "float64"),
        ("b", "float64"),
        ("a", "float64"),
    ],
}


def _spell(desc: Any) -> str:
    node, arg = desc
    if node == Nodetype.BASE:
        return str(arg[0])
    if node == Nodetype.NAME:
        return str(arg)
    (subnode, subarg), count = arg
    inner = subarg[0] if subnode == Nodetype.BASE else subarg
    return f"{inner}[{count or ''}]"


@pytest.mark.parametrize("typename", sorted(FOXGLOVE_FIELDS))
def test_foxglove_fields_exactly(typename: str) -> None:
    fields = [(n, _spell(d)) for n, d in get_typestore().fielddefs[typename][1]]
    assert fields == FOXGLOVE_FIELDS[typename]


def test_foxglove_schema_names_exact() -> None:
    assert TOPIC_TYPES["/lock/annotations"] == "foxglove_msgs/msg/ImageAnnotations"
    assert TOPIC_TYPES["/camera/video"] == "foxglove_msgs/msg/CompressedVideo"
    consts = get_typestore().fielddefs["foxglove_msgs/msg/PointsAnnotation"][0]
    assert ("LINE_LOOP", "uint8", 2) in consts


def test_msgdef_layout_as_rosbag2() -> None:
    text = msgdef("rovlock_msgs/msg/Track")
    blocks = text.split("=" * 80 + "\n")
    assert blocks[0].startswith("std_msgs/Header header\nuint64 frame_seq\n")
    names = [b.splitlines()[0] for b in blocks[1:]]
    assert names == [
        "MSG: std_msgs/Header",
        "MSG: builtin_interfaces/Time",
        "MSG: rovlock_msgs/Box",
    ]


def test_typestore_cached_and_based_on_humble() -> None:
    assert get_typestore() is get_typestore()
    assert "sensor_msgs/msg/CompressedImage" in get_typestore().fielddefs
    assert SCHEMA_VERSION.count(".") == 1


def test_unknown_names_are_one_line_errors() -> None:
    with pytest.raises(RecorderError, match="unknown message type"):
        msgdef("rovlock_msgs/msg/Nope")
    with pytest.raises(RecorderError, match="not found"):
        schema_text("nope.json")
