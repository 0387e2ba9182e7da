"""Message types of a recording: the rosbags typestore, schema texts, session metadata.

The ROS 2 base types (``std_msgs``, ``sensor_msgs``, ``builtin_interfaces``, ...) come from
rosbags' Humble store; the two Foxglove types (``foxglove_msgs/msg/ImageAnnotations`` with its
dependencies, ``foxglove_msgs/msg/CompressedVideo``) and rovlock's own ``rovlock_msgs`` come
from the ``.msg`` files in ``schema/``, shipped in the wheel as the resource package
``rovlock_schema`` and read with importlib.resources, so they work after a plain
``pip install .``.

- ``get_typestore()``: the cached typestore with all of them registered;
- ``msgdef(typename)``: the ``ros2msg`` schema text with its dependencies, as rosbag2 writes
  it into MCAP schemas (the type's definition, then ``====...`` + ``MSG: pkg/Type`` blocks);
- ``schema_text(name)`` / ``schema_path(name)``: any file in ``schema/``;
- ``validate_metadata(meta)``: the session metadata against ``session.schema.json``;
- ``metadata_to_mcap(meta)`` / ``metadata_from_mcap(record)``: the MCAP metadata record form.
"""

from __future__ import annotations

import functools
import json
from collections.abc import Iterator, Mapping
from importlib import resources
from importlib.resources.abc import Traversable
from pathlib import Path
from typing import Any

from rosbags.typesys import Stores, get_types_from_msg
from rosbags.typesys import get_typestore as _rosbags_typestore
from rosbags.typesys.store import Typestore

from recorder.errors import RecorderError

#: version of the message definitions and of session.schema.json (MAJOR.MINOR)
SCHEMA_VERSION = "1.0"

#: the ROS distribution whose base types recordings use
BASE_STORE = Stores.ROS2_HUMBLE

#: name of the MCAP metadata record that holds the session metadata
METADATA_NAME = "rovlock.session"

#: rovlock's own message types (schema/*.msg)
ROVLOCK_TYPES = (
    "rovlock_msgs/msg/Box",
    "rovlock_msgs/msg/Track",
    "rovlock_msgs/msg/Deviation",
    "rovlock_msgs/msg/Command",
    "rovlock_msgs/msg/Event",
    "rovlock_msgs/msg/MavlinkFrame",
    "rovlock_msgs/msg/SimTruth",
)

#: the Foxglove types (schema/foxglove_msgs/*.msg), as Foxglove publishes them for ROS 2
FOXGLOVE_TYPES = (
    "foxglove_msgs/msg/Point2",
    "foxglove_msgs/msg/Color",
    "foxglove_msgs/msg/CircleAnnotation",
    "foxglove_msgs/msg/PointsAnnotation",
    "foxglove_msgs/msg/TextAnnotation",
    "foxglove_msgs/msg/ImageAnnotations",
    "foxglove_msgs/msg/CompressedVideo",
)

#: every type a recording uses, by topic (the recording table of docs/recorder.md)
TOPIC_TYPES: dict[str, str] = {
    "/camera/image/compressed": "sensor_msgs/msg/CompressedImage",
    "/camera/video": "foxglove_msgs/msg/CompressedVideo",
    "/camera/camera_info": "sensor_msgs/msg/CameraInfo",
    "/vehicle/imu": "sensor_msgs/msg/Imu",
    "/vehicle/mavlink": "rovlock_msgs/msg/MavlinkFrame",
    "/lock/track": "rovlock_msgs/msg/Track",
    "/lock/deviation": "rovlock_msgs/msg/Deviation",
    "/lock/command": "rovlock_msgs/msg/Command",
    "/lock/annotations": "foxglove_msgs/msg/ImageAnnotations",
    "/lock/event": "rovlock_msgs/msg/Event",
    "/sim/truth": "rovlock_msgs/msg/SimTruth",
}


def _schema_root() -> Traversable:
    """The ``rovlock_schema`` resource folder (installed wheel or editable checkout)."""
    try:
        return resources.files("rovlock_schema")
    except NotADirectoryError:
        # Python 3.11 + setuptools' editable finder: the namespace __path__ holds a path-hook
        # placeholder that importlib.resources' MultiplexedPath rejects; use the real folder.
        import rovlock_schema

        for entry in rovlock_schema.__path__:
            if Path(entry).is_dir():
                return Path(entry)
        raise
    except ModuleNotFoundError as exc:
        msg = f"schema files not found (package rovlock_schema missing: {exc})"
        raise RecorderError(msg) from None


def schema_path(name: str) -> Traversable:
    """A file in ``schema/``, e.g. ``"session.schema.json"`` or ``"foxglove_msgs/Color.msg"``."""
    node = _schema_root()
    for part in name.split("/"):
        node = node.joinpath(part)
    if not node.is_file():
        msg = f"schema file {name!r} not found in rovlock_schema"
        raise RecorderError(msg)
    return node


def schema_text(name: str) -> str:
    """The text of a file in ``schema/``."""
    return schema_path(name).read_text(encoding="utf-8")


def msg_file(typename: str) -> str:
    """The ``schema/`` file name of one of our types, e.g. ``rovlock_msgs/Track.msg``."""
    pkg, kind, name = typename.split("/")
    if kind != "msg" or typename not in ROVLOCK_TYPES + FOXGLOVE_TYPES:
        msg = f"{typename!r} is not a type defined in schema/"
        raise RecorderError(msg)
    return f"{name}.msg" if pkg == "rovlock_msgs" else f"{pkg}/{name}.msg"


def iter_msg_texts() -> Iterator[tuple[str, str]]:
    """(typename, .msg text) for every type defined in ``schema/``."""
    for typename in FOXGLOVE_TYPES + ROVLOCK_TYPES:
        yield typename, schema_text(msg_file(typename))


@functools.cache
def get_typestore() -> Typestore:
    """The typestore of recordings: ROS 2 Humble + foxglove_msgs + rovlock_msgs (cached)."""
    store = _rosbags_typestore(BASE_STORE)
    types: dict[str, Any] = {}
    for typename, text in iter_msg_texts():
        try:
            types.update(get_types_from_msg(text, typename))
        except Exception as exc:  # noqa: BLE001 - rosbags' parse errors have no common base
            msg = f"cannot parse {msg_file(typename)}: {exc}"
            raise RecorderError(msg) from None
    store.register(types)
    return store


@functools.cache
def msgdef(typename: str) -> str:
    """The ``ros2msg`` schema text of ``typename`` with every dependency, as rosbag2 writes it.

    The type's own fields first, then for each type it uses, a line of 80 ``=``, a line
    ``MSG: pkg/Type`` and that type's fields (rosbags ``Typestore.generate_msgdef``).
    """
    store = get_typestore()
    if typename not in store.fielddefs:
        msg = f"unknown message type {typename!r}"
        raise RecorderError(msg)
    text, _ = store.generate_msgdef(typename, ros_version=2)
    return text


@functools.cache
def session_schema() -> dict[str, Any]:
    """``session.schema.json`` as a dict."""
    schema: dict[str, Any] = json.loads(schema_text("session.schema.json"))
    return schema


@functools.cache
def session_validator() -> Any:
    """The validator of ``session.schema.json`` (cached: jsonschema's import alone is ~0.3 s,
    which a live lock would otherwise pay when it opens its first recording)."""
    import jsonschema

    return jsonschema.Draft202012Validator(session_schema())


def validate_metadata(meta: Mapping[str, Any]) -> None:
    """Check session metadata against ``session.schema.json``; RecorderError with the reason."""
    validator = session_validator()
    errors = sorted(validator.iter_errors(dict(meta)), key=lambda e: list(e.absolute_path))
    if errors:
        first = errors[0]
        where = "/".join(str(p) for p in first.absolute_path) or "(top level)"
        more = f" (and {len(errors) - 1} more)" if len(errors) > 1 else ""
        msg = f"session metadata invalid at {where}: {first.message}{more}"
        raise RecorderError(msg)


def metadata_to_mcap(meta: Mapping[str, Any]) -> dict[str, str]:
    """The MCAP metadata record form (a str->str map): each top-level value as JSON text."""
    return {key: json.dumps(value, sort_keys=True) for key, value in meta.items()}


#: the key of a metadata record's own checksum (MCAP metadata records carry no CRC):
#: ``"crc32:XXXXXXXX"`` over the other keys and values (``metadata_checksum``)
CHECKSUM_KEY = "rovlock.crc32"


def metadata_checksum(record: Mapping[str, str]) -> str:
    """The checksum of a metadata record's keys and values (its own key left out), in
    sorted key order, each key and value UTF-8 and NUL-terminated: ``"crc32:%08x"``."""
    import zlib

    crc = 0
    for key in sorted(k for k in record if k != CHECKSUM_KEY):
        crc = zlib.crc32(key.encode("utf-8", "surrogatepass") + b"\0", crc)
        crc = zlib.crc32(record[key].encode("utf-8", "surrogatepass") + b"\0", crc)
    return f"crc32:{crc:08x}"


def with_checksum(record: Mapping[str, str]) -> dict[str, str]:
    """The record with its checksum added (what the writer stores)."""
    out = {k: v for k, v in record.items() if k != CHECKSUM_KEY}
    out[CHECKSUM_KEY] = json.dumps(metadata_checksum(out))
    return out


def checksum_problem(record: Mapping[str, str]) -> str:
    """Why the record's checksum does not hold ("" when it does, or when it has none: a
    file from before the checksum)."""
    if CHECKSUM_KEY not in record:
        return ""
    try:
        stored = json.loads(record[CHECKSUM_KEY])
    except ValueError:
        stored = record[CHECKSUM_KEY]
    got = metadata_checksum(record)
    if stored != got:
        return f"checksum mismatch (stored {str(stored)[:20]}, computed {got})"
    return ""


def metadata_from_mcap(record: Mapping[str, str]) -> dict[str, Any]:
    """Inverse of ``metadata_to_mcap`` (the checksum left out: ``checksum_problem``
    checks it); a value that is not JSON stays a string."""
    out: dict[str, Any] = {}
    for key, value in record.items():
        if key == CHECKSUM_KEY:
            continue
        try:
            out[key] = json.loads(value)
        except ValueError:
            out[key] = value
    return out
