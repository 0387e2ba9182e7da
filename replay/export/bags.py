"""Export a recording to a ROS 1 bag or a ROS 2 bag folder (mcap or sqlite3 storage).

A recording is already a ``ros2`` MCAP file, so the ROS 2 exports copy every message's CDR
bytes as they are; the ROS 1 export turns each message into ROS 1 serialisation with
rosbags (``cdr_to_ros1``: the same fields, plus ``Header.seq`` = 0).  Either way every
topic and message is kept with its recorded ``log_time`` as the bag time, so the header
stamps inside the messages and the bag's own times are those of the recording.

Bags describe themselves:

- ROS 1: each connection carries its ``message_definition`` and MD5 sum computed by
  rosbags over ROS 1 Noetic's base types (so ``sensor_msgs/CompressedImage`` has Noetic's
  own MD5) plus the ``foxglove_msgs`` and ``rovlock_msgs`` definitions of ``schema/``;
  the session metadata is one latched ``std_msgs/String`` on ``/rovlock/session`` (JSON);
- ROS 2: ``metadata.yaml`` is complete (every topic with its type, QoS, RIHS01 type hash
  and message count, start, duration, storage) and carries the session metadata, the
  configuration attachment and the source name in ``custom_data``.

Outputs are written under a temporary ``.part`` name and given their final name only
when complete; an existing output is never overwritten, a failed export leaves nothing.
A truncated recording (a ``.part`` file or one without its MCAP footer) is refused with
a pointer to ``rovlock recover``.  Every chunk's CRC is checked before anything is
written: a damaged recording is refused (``DamagedError``, exit 1), or with ``salvage``
exported without its damaged chunks, the bag saying what it misses (``rovlock.skipped``
in the ROS 2 ``custom_data`` and in the ROS 1 ``/rovlock/session`` message).
"""

from __future__ import annotations

import functools
import json
import shutil
import sqlite3
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any, Literal

from recorder.errors import RovlockError
from recorder.files import part_path_for
from replay.errors import ReplayError
from replay.export.output import (
    ExportResult,
    check_exportable,
    publish,
    refuse_existing,
    tree_bytes,
)
from replay.source import open_log

#: export targets: name -> (ROS version, rosbag2 storage or "")
TARGETS: dict[str, tuple[int, str]] = {
    "rosbag1": (1, ""),
    "rosbag2": (2, "mcap"),
    "rosbag2-sqlite3": (2, "sqlite3"),
}
#: ROS 1 topic that carries the session metadata (JSON in a std_msgs/String, latched)
SESSION_TOPIC = "/rovlock/session"
#: rosbag2 metadata.yaml version written (9: Jazzy; Humble reads up to 8, see docs)
ROSBAG2_VERSION: Literal[9] = 9


@functools.cache
def ros1_typestore() -> Any:
    """ROS 1 Noetic's types plus the foxglove_msgs and rovlock_msgs definitions.

    The base types come from Noetic (``std_msgs/Header`` with ``seq``, ``time``), so the
    definitions and MD5 sums are the ones a ROS 1 system computes for the same types.
    """
    from rosbags.typesys import Stores, get_typestore

    from recorder.typestore import FOXGLOVE_TYPES, ROVLOCK_TYPES
    from recorder.typestore import get_typestore as recording_typestore

    src = recording_typestore()
    store = get_typestore(Stores.ROS1_NOETIC)
    store.register({t: src.fielddefs[t] for t in FOXGLOVE_TYPES + ROVLOCK_TYPES})
    return store


def ros1_msgdef(typename: str) -> tuple[str, str]:
    """(ROS 1 message definition text, MD5 sum) of a recording type."""
    store = ros1_typestore()
    if typename not in store.fielddefs:
        msg = f"type {typename} has no ROS 1 definition"
        raise ReplayError(msg)
    text, md5 = store.generate_msgdef(typename)
    return text, md5


def _check_ros1_wire(typename: str) -> None:
    """A base type whose ROS 1 form has other fields than ROS 2's cannot be copied."""
    from rosbags.convert.converter import is_same_wireformat

    from recorder.typestore import get_typestore as recording_typestore

    if not is_same_wireformat(recording_typestore(), ros1_typestore(), typename, typename):
        msg = f"type {typename} differs between ROS 2 and ROS 1; cannot export it to rosbag1"
        raise ReplayError(msg)


class _Sink:
    """One output bag: connections made on a topic's first message, then raw writes."""

    def __init__(
        self, target: str, staging: Path, recording: Any, skipped: tuple[str, ...] = ()
    ) -> None:
        self.target = target
        self.skipped = skipped
        self.version, storage = TARGETS[target]
        self.recording = recording
        self._conns: dict[str, tuple[Any, Callable[[bytes], Any]]] = {}
        self._qos: dict[str, Any] = {}
        if self.version == 1:
            from rosbags.rosbag1 import Writer as Writer1

            self.writer: Any = Writer1(staging)
        else:
            from rosbags.rosbag2 import StoragePlugin
            from rosbags.rosbag2 import Writer as Writer2

            plugin = StoragePlugin.MCAP if storage == "mcap" else StoragePlugin.SQLITE3
            self.writer = Writer2(staging, version=ROSBAG2_VERSION, storage_plugin=plugin)
            for key, value in self._custom_data().items():
                self.writer.set_custom_data(key, value)
        self.writer.open()

    def _custom_data(self) -> dict[str, str]:
        from lockctl import __version__

        data = {
            "rovlock.session": json.dumps(self.recording.metadata, sort_keys=True),
            "rovlock.source": self.recording.path.name,
            "rovlock.exported_by": f"rovlock {__version__}",
        }
        config = config_text(self.recording)
        if config:
            data["rovlock.config"] = config
        if self.skipped:  # a salvaged export says what it is missing
            data["rovlock.skipped"] = json.dumps(list(self.skipped))
        return data

    def write_session(self, stamp_ns: int) -> None:
        """ROS 1 only: the session metadata as one latched message before the first one."""
        from rosbags.typesys import Stores, get_typestore

        store = get_typestore(Stores.ROS1_NOETIC)
        typename = "std_msgs/msg/String"
        text, md5 = store.generate_msgdef(typename)
        conn = self.writer.add_connection(
            SESSION_TOPIC, typename, msgdef=text, md5sum=md5, callerid="/rovlock", latching=1
        )
        meta = {**self._custom_data(), "rovlock.session": self.recording.metadata}
        payload = store.serialize_ros1(
            store.types[typename](data=json.dumps(meta, sort_keys=True)), typename
        )
        self.writer.write(conn, stamp_ns, payload)

    def _connect(self, topic: str, typename: str) -> tuple[Any, Callable[[bytes], Any]]:
        from recorder.typestore import get_typestore as recording_typestore

        src = recording_typestore()
        if typename not in src.fielddefs:
            msg = f"{self.recording.path.name}: topic {topic} has unknown type {typename}"
            raise ReplayError(msg)
        if self.version == 1:
            _check_ros1_wire(typename)
            text, md5 = ros1_msgdef(typename)
            conn = self.writer.add_connection(
                topic, typename, msgdef=text, md5sum=md5, callerid="/rovlock"
            )
            convert: Callable[[bytes], Any] = functools.partial(src.cdr_to_ros1, typename=typename)
        else:
            from rosbags.rosbag2.metadata import parse_qos

            from recorder.convert import QOS_RELIABLE

            recorded = self.recording.channel_metadata.get(topic, {}).get("offered_qos_profiles")
            text = recorded or QOS_RELIABLE
            if text not in self._qos:  # YAML parsing is slow and every topic has the same
                self._qos[text] = parse_qos(text)
            qos = self._qos[text]
            conn = self.writer.add_connection(
                topic, typename, typestore=src, offered_qos_profiles=qos
            )
            convert = memoryview
        self._conns[topic] = (conn, convert)
        return conn, convert

    def write(self, topic: str, typename: str, log_time: int, data: bytes) -> None:
        entry = self._conns.get(topic)
        if entry is None:
            entry = self._connect(topic, typename)
        conn, convert = entry
        self.writer.write(conn, log_time, convert(data))

    @property
    def topics(self) -> int:
        return len(self._conns)

    def close(self) -> None:
        self.writer.close()

    def abort(self) -> None:
        try:
            self.writer.abort()
        except Exception:  # noqa: BLE001 - cleaning up after the real error
            pass


def _staging_for(output: Path, version: int) -> tuple[Path, Path]:
    """(staging path the writer writes, what to remove on failure).

    ROS 1: ``NAME.bag.part`` beside the output.  ROS 2: ``.NAME.part/NAME`` (rosbags names
    the storage file after the folder, so the folder must have its final name already).
    """
    if version == 1:
        part = part_path_for(output)
        return part, part
    holder = output.with_name(f".{part_path_for(output).name}")
    return holder / output.name, holder


def export_bag(
    source: Path,
    target: str,
    out: Path,
    *,
    salvage: bool = False,
    clock: Callable[[], int] = time.perf_counter_ns,
) -> ExportResult:
    """Export one recording to the bag ``target`` (a key of ``TARGETS``) at ``out``; see the
    module docstring.  ReplayError on bad input, ``DamagedError`` for a damaged one unless
    ``salvage`` (then its intact messages are exported and ``skipped`` says what was left
    out).  Reached through ``replay.export.targets.export_recording``."""
    refuse_existing(out)
    if TARGETS[target][0] == 1 and out.suffix != ".bag":
        msg = f"{out}: a ROS 1 bag name must end in .bag (ROS tools and rosbags go by it)"
        raise ReplayError(msg)
    if not out.parent.is_dir():
        msg = f"cannot write {out}: folder {out.parent} does not exist"
        raise ReplayError(msg)
    t0 = clock()
    with open_log(source) as recording:
        skipped = check_exportable(recording, source, salvage=salvage)
        version = TARGETS[target][0]
        staging, cleanup = _staging_for(out, version)
        if cleanup.exists():
            msg = f"{cleanup} exists (a stopped export?); remove it and export again"
            raise ReplayError(msg)
        sink = None
        count = 0
        try:
            if version == 2:  # inside the try: a signal right after it still removes it
                cleanup.mkdir()
            sink = _Sink(target, staging, recording, skipped)
            if version == 1:
                sink.write_session(recording.start_ns)
            for topic, typename, log_time, data in recording.messages(skip_damaged=salvage):
                sink.write(topic, typename, log_time, data)
                count += 1
            topics = sink.topics
            sink.close()
            sink = None
            publish(staging, out)
        except BaseException as exc:
            if sink is not None:
                sink.abort()
            _remove(cleanup)
            if isinstance(exc, RovlockError):  # ours, or damage verify() could not see (a race)
                raise
            # a fault of the disk (full, a file size limit, the folder removed): sqlite says
            # "database or disk is full", rosbags wraps it in a WriterError
            if isinstance(exc, OSError):
                msg = f"cannot write {out}: {exc.strerror or exc}; nothing was left behind"
                raise ReplayError(msg, status=1) from None
            if isinstance(exc, sqlite3.Error) or type(exc).__name__ == "WriterError":
                msg = f"cannot write {out}: {exc}; nothing was left behind"
                raise ReplayError(msg, status=1) from None
            raise
    seconds = (clock() - t0) / 1e9
    return ExportResult(source, target, out, count, topics, tree_bytes(out), seconds, skipped)


def _remove(path: Path) -> None:
    """Remove a staging file or folder of ours (never the output, never a recording)."""
    if path.is_dir():
        shutil.rmtree(path, ignore_errors=True)
    else:
        path.unlink(missing_ok=True)


def config_text(recording: Any) -> str:
    """The ``config.toml`` attachment of a recording, "" when it has none."""
    for att in recording.attachments():
        if att.name == "config.toml":
            return bytes(att.data).decode("utf-8", "replace")
    return ""
