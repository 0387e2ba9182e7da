"""The MCAP side of the session writer's thread: one ``ros2`` file, its schemas, channels,
message sequences and chunks.  Only the writer thread calls it (no locking here)."""

from __future__ import annotations

import os
from dataclasses import dataclass
from typing import Any

from mcap.writer import CompressionType, IndexType, Writer

from recorder.errors import RecorderError
from recorder.typestore import METADATA_NAME, metadata_to_mcap, validate_metadata, with_checksum

#: MCAP metadata record names written by the writer (the session one is typestore's)
SESSION_METADATA = METADATA_NAME
STATS_METADATA = "rovlock.stats"
#: name of the configuration attachment
CONFIG_ATTACHMENT = "config.toml"

_datasync = getattr(os, "fdatasync", os.fsync)
#: write MCAP's CRCs (chunks, data section, summary); only perf/perf_crc.py turns it off,
#: to measure what writing them costs
WRITE_CRCS = True


@dataclass(frozen=True)
class WriterStats:
    """A snapshot of the writer's counters (cheap; any thread, any rate)."""

    records: int  # records written to the file
    frames: int  # camera frames written
    bytes: int  # bytes handed to the file so far
    drops: int  # records refused by submit (queue full, or after an error)
    queued: int  # records waiting on the writer thread
    duration_s: float  # log time from the first to the last submitted record


def library() -> str:
    """The MCAP header's library field: rovlock's and mcap's versions."""
    from importlib.metadata import PackageNotFoundError, version

    try:
        return f"rovlock {version('rovlock')}; mcap-python {version('mcap')}"
    except PackageNotFoundError:
        return "rovlock"


def check_name(path: os.PathLike[str], metadata: dict[str, Any]) -> None:
    """The file is named by the scheme, the metadata is valid and says the same name."""
    from pathlib import Path

    from recorder.naming import parse_name

    name = Path(path).name
    acq = parse_name(name)
    validate_metadata(metadata)
    said = metadata["acquisition"]
    named = {
        "name": name,
        "disturbance": acq.disturbance,
        "object": acq.object,
        "tracker": acq.tracker,
        "repeat": acq.repeat,
    }
    for key, value in named.items():
        if said.get(key) != value:
            msg = (
                f"{name}: the session metadata says acquisition {key} "
                f"{said.get(key)!r}, the file name says {value!r}"
            )
            raise RecorderError(msg)


class McapOut:
    """Writes records' messages to an open binary file ``fh`` as MCAP (see the writer)."""

    def __init__(
        self, fh: Any, *, chunk_bytes: int, converter: Any, crcs: bool | None = None
    ) -> None:
        crcs = WRITE_CRCS if crcs is None else crcs
        self.fh = fh
        self.converter = converter
        # MCAP's CRCs: every chunk's, the summary's (mcap's defaults) and the data
        # section's (off by default in mcap: a change anywhere before the summary, the
        # metadata and message indexes included, is then caught)
        self.mcap = Writer(
            fh,
            chunk_size=chunk_bytes,
            compression=CompressionType.NONE,
            index_types=IndexType.ALL,
            enable_crcs=crcs,
            enable_data_crcs=crcs,
        )
        self._channels: dict[str, int] = {}
        self._schemas: dict[str, int] = {}
        self._sequences: dict[int, int] = {}
        # every chunk repeats the schemas and channels (mcap writes them only into the
        # chunk where they were registered): a chunk stays readable when an earlier one
        # is damaged (``rovlock recover`` of a .part whose first chunk is damaged)
        self._builder: Any = getattr(self.mcap, "_Writer__chunk_builder", None)
        self._chunk_bytes = chunk_bytes
        self._defs: list[Any] = []  # (schema or channel record) in registration order

    def start(self, *, library: str, metadata: dict[str, Any], config_text: str, now: int) -> None:
        """Header, the session metadata and the configuration attachment, flushed: even a
        file cut right after this describes itself."""
        self.mcap.start(profile="ros2", library=library)
        self.mcap.add_metadata(SESSION_METADATA, with_checksum(metadata_to_mcap(metadata)))
        self.mcap.add_attachment(
            create_time=now,
            log_time=now,
            name=CONFIG_ATTACHMENT,
            media_type="text/plain",
            data=config_text.encode(),
        )
        self.flush()

    def add(self, messages: Any, log_time: int, frame_seq: int | None) -> None:
        """The converted messages of one record, all at ``log_time``."""
        for topic, typename, data, publish_time in messages:
            publish_time = max(0, publish_time)  # MCAP times are unsigned
            channel = self._channels.get(topic)
            if channel is None:
                channel = self._register(topic, typename)
            elif self._builder is not None and self._builder.num_messages == 0:
                self._repeat_definitions()
            seq = self._sequences[channel] = self._sequences[channel] + 1
            if frame_seq is not None:
                # the camera message types have no sequence field: the MCAP message sequence
                # carries the frame's frame_seq, so gaps (dropped frames) stay visible
                seq = frame_seq & 0xFFFFFFFF
            self.mcap.add_message(channel, log_time, data, publish_time, seq)

    def _register(self, topic: str, typename: str) -> int:
        from mcap.records import Channel, Schema

        if self._builder is not None and self._builder.num_messages == 0:
            self._repeat_definitions()
        schema = self._schemas.get(typename)
        if schema is None:
            text = self.converter.schema_text(typename).encode()
            schema = self.mcap.register_schema(typename, "ros2msg", text)
            self._schemas[typename] = schema
            self._defs.append(Schema(id=schema, name=typename, encoding="ros2msg", data=text))
        meta = {"offered_qos_profiles": self.converter.qos(topic)}
        channel = self.mcap.register_channel(topic, "cdr", schema, meta)
        self._defs.append(
            Channel(
                id=channel, topic=topic, message_encoding="cdr", metadata=meta, schema_id=schema
            )
        )
        self._channels[topic] = channel
        self._sequences[channel] = 0
        return channel

    def _repeat_definitions(self) -> None:
        """A new chunk is open and empty: put every schema and channel known so far into
        it first (once per chunk: the chunk then has messages).  Not when they would
        take more than half a chunk (tests' tiny chunks): chunks would then
        close after a message or two."""
        builder = self._builder
        if builder.count or not self._defs:
            return  # already repeated in this chunk, or nothing to repeat
        for rec in self._defs:
            rec.write(builder.record_writer)
        if builder.count * 2 > self._chunk_bytes:
            builder.record_writer.end()  # too big to repeat: take them back
            self._builder = None

    def flush(self) -> None:
        self.mcap.flush()  # type: ignore[no-untyped-call]  # closes the open chunk, writes its indexes, flushes the stream

    def sync(self) -> None:
        """To the disk, not only the kernel: a power cut then costs about a chunk too."""
        _datasync(self.fh.fileno())
        # the file or its folder removed under us: the data would go nowhere
        if os.fstat(self.fh.fileno()).st_nlink == 0:
            raise FileNotFoundError(2, "the file was removed while recording")

    def finish(self, stats: dict[str, Any]) -> int:
        """The stats metadata, the summary and footer, synced; the file's size."""
        self.mcap.add_metadata(STATS_METADATA, with_checksum(metadata_to_mcap(stats)))
        self.mcap.finish()  # type: ignore[no-untyped-call]  # mcap's Writer is untyped
        self.fh.flush()
        os.fsync(self.fh.fileno())
        size = int(self.fh.tell())
        self.fh.close()
        return size


class ClosedFile:
    """Stands in for the file after a failure, so stray calls fail as OSError."""

    def _closed(self, *args: object) -> Any:
        raise OSError(9, "the recording file was closed after an error")

    write = flush = tell = fileno = _closed

    def close(self) -> None:
        return None
