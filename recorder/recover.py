"""Salvage a truncated MCAP recording (``NAME.mcap.part``) into a valid, indexed file.

A crash (SIGKILL, power cut, full disk) leaves a ``.part`` file without its
summary and footer, and possibly with half a record at the end.  The mcap
reader can read such a file only as a stream, and has no recover function, so
``recover`` walks it record by record with mcap's record classes, stops cleanly
at the first record that is incomplete or corrupt (a chunk whose CRC does not
match, an impossible opcode or length), and writes everything before it --
header profile, schemas, channels, messages with their log and publish times
and sequence numbers, metadata and attachments -- to a new file with chunk
indexes, statistics and a summary.  A ``rovlock.recovery`` metadata record says
what was salvaged from what.

The source is only read; the output is written as ``OUT.recovering`` and then linked
to ``OUT``, and is never put over an existing file.
"""

from __future__ import annotations

import io
import json
import os
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from mcap.records import Attachment, Channel, Header, Message, Metadata, Schema
from mcap.writer import CompressionType, IndexType, Writer

from recorder.errors import DamagedError, RecorderError
from recorder.files import create_exclusive, final_path_for, publish
from recorder.read.scan import MAGIC, Scan
from recorder.typestore import METADATA_NAME, checksum_problem, metadata_to_mcap, with_checksum

__all__ = ["MAGIC", "RECOVERY_METADATA", "RecoveryReport", "Scan", "default_output", "recover"]

RECOVERY_METADATA = "rovlock.recovery"
RECOVERING_SUFFIX = ".recovering"


@dataclass
class RecoveryReport:
    """What ``recover`` salvaged."""

    source: Path
    output: Path
    source_bytes: int
    salvaged_bytes: int = 0  # offset just past the last complete record used
    complete: bool = False  # the source had its data end (it was not truncated)
    stopped: str = ""  # why reading stopped early ("" when complete)
    messages: int = 0
    chunks: int = 0
    schemas: int = 0
    channels: int = 0
    metadata: int = 0
    attachments: int = 0
    first_log_time: int = 0
    last_log_time: int = 0
    topics: dict[str, int] = field(default_factory=dict)
    skipped: list[str] = field(default_factory=list)  # damaged chunks left out

    @property
    def lost_bytes(self) -> int:
        return self.source_bytes - self.salvaged_bytes

    def summary(self) -> str:
        span = (self.last_log_time - self.first_log_time) / 1e9 if self.messages else 0.0
        state = "complete" if self.complete else f"truncated ({self.stopped})"
        return (
            f"{self.source.name}: {state}; salvaged {self.messages} messages on "
            f"{len(self.topics)} topics ({span:.1f} s), {self.metadata} metadata, "
            f"{self.attachments} attachments; {self.salvaged_bytes} of {self.source_bytes} "
            f"bytes used -> {self.output}" + "".join(f"; skipped damaged {d}" for d in self.skipped)
        )


def default_output(source: Path) -> Path:
    """``NAME.mcap.part`` -> ``NAME.mcap``; any other name -> ``NAME.recovered.mcap``."""
    final = final_path_for(source)
    if final is not None:
        return final
    stem = source.name.removesuffix(".mcap")
    return source.with_name(f"{stem}.recovered.mcap")


def recover(
    source: str | os.PathLike[str], output: str | os.PathLike[str] | None = None
) -> RecoveryReport:
    """Salvage ``source`` into ``output`` (default: see ``default_output``)."""
    src = Path(source)
    out = Path(output) if output is not None else default_output(src)
    _check_paths(src, out)
    size = src.stat().st_size
    report = RecoveryReport(source=src, output=out, source_bytes=size)
    # not OUT.part: for the default output that is the source itself
    tmp = out.with_name(out.name + RECOVERING_SUFFIX)
    fh = create_exclusive(
        tmp,
        cannot=f"cannot write {tmp}",
        taken=f"{tmp} exists already; remove it or choose another output with -o",
    )
    try:
        with fh, open(src, "rb") as inp:
            _Salvage(inp, fh, report).run()
            fh.flush()
            os.fsync(fh.fileno())
    except BaseException as exc:
        tmp.unlink(missing_ok=True)
        if isinstance(exc, OSError):
            msg = f"cannot recover {src.name}: {exc.strerror or exc}"
            raise RecorderError(msg, status=1) from None
        raise
    publish(tmp, out)
    return report


def _check_paths(src: Path, out: Path) -> None:
    if not src.exists():
        msg = f"{src} does not exist"
        raise RecorderError(msg)
    if not src.is_file():
        msg = f"{src} is not a file"
        raise RecorderError(msg)
    if src.stat().st_size == 0:
        msg = f"{src} is empty: nothing to recover"
        raise RecorderError(msg)
    with open(src, "rb") as f:
        if f.read(len(MAGIC)) != MAGIC:
            msg = f"{src} is not an MCAP file (no MCAP magic at its start)"
            raise RecorderError(msg)
    if not out.name.endswith(".mcap"):
        msg = f"{out}: the output name must end in .mcap"
        raise RecorderError(msg)
    if out.exists():
        msg = f"{out} exists already; it is never overwritten (choose another with -o)"
        raise RecorderError(msg)
    if out.resolve() == src.resolve():
        msg = f"{out} is the source itself; choose another output with -o"
        raise RecorderError(msg)
    if not out.parent.is_dir():
        msg = f"folder {out.parent} does not exist"
        raise RecorderError(msg)


class _Salvage:
    """One pass over the source, writing the new file as it goes."""

    def __init__(self, inp: io.BufferedReader, out: Any, report: RecoveryReport) -> None:
        self.scan = Scan(inp, report.source_bytes)
        self.report = report
        self.out = out
        self.writer: Writer | None = None
        self.schemas: dict[int, int] = {}  # source schema id -> new id
        self.channels: dict[int, int] = {}  # source channel id -> new id
        self.topics: dict[int, str] = {}
        self.has_session = False
        # a finished file's summary repeats its schemas and channels: messages of chunks
        # after a damaged chunk that defined them stay readable (older files, which do
        # not repeat them in every chunk)
        self.summary_schemas, self.summary_channels = _summary_definitions(inp, report)

    def run(self) -> None:
        for rec in self.scan:
            if isinstance(rec, Header):
                self._start(rec)
            elif isinstance(rec, Metadata):
                assert self.writer is not None
                bad = checksum_problem(rec.metadata)
                if bad or (rec.name == METADATA_NAME and not _all_json(rec.metadata)):
                    self.report.skipped.append(f"{rec.name} metadata ({bad or 'not JSON'})")
                    continue
                self.writer.add_metadata(rec.name, rec.metadata)
                self.report.metadata += 1
                self.has_session = self.has_session or rec.name == METADATA_NAME
            elif isinstance(rec, Attachment):
                assert self.writer is not None
                self.writer.add_attachment(
                    rec.create_time, rec.log_time, rec.name, rec.media_type, rec.data
                )
                self.report.attachments += 1
            else:
                self._copy(rec)
        rep, scan = self.report, self.scan
        rep.salvaged_bytes, rep.complete, rep.stopped = (
            scan.salvaged_bytes,
            scan.complete,
            scan.stopped,
        )
        rep.chunks = scan.chunks
        rep.skipped.extend(d.describe(rep.first_log_time) for d in scan.damage)
        if self.writer is None:
            msg = f"{self.report.source} has no MCAP header record: nothing to recover"
            raise RecorderError(msg)
        if not self.has_session:
            # without it no rovlock command can read the result: write nothing, say why
            damaged = [d for d in rep.skipped if d.startswith(f"{METADATA_NAME} metadata (")]
            where = (
                f"damaged: {damaged[0].split(' (', 1)[1].rstrip(')')}"
                if damaged
                else f"stopped at byte {scan.salvaged_bytes}: {scan.stopped}"
                if scan.stopped
                else "it has none"
            )
            msg = (
                f"{rep.source.name}: its {METADATA_NAME} metadata cannot be salvaged "
                f"({where}); {rep.messages} messages before it; no file written, nothing "
                "rovlock could read"
            )
            raise DamagedError(msg)
        self._finish()

    def _start(self, header: Header) -> None:
        self.writer = Writer(
            self.out,
            chunk_size=4 * 1024 * 1024,
            compression=CompressionType.NONE,
            index_types=IndexType.ALL,
            enable_data_crcs=True,
        )
        self.writer.start(profile=header.profile, library=header.library)

    def _copy(self, rec: Any) -> None:
        assert self.writer is not None
        if isinstance(rec, Message):
            channel = self.channels.get(rec.channel_id)
            if channel is None and rec.channel_id in self.summary_channels:
                ch = self.summary_channels[rec.channel_id]
                if ch.schema_id in self.summary_schemas:
                    self._copy(self.summary_schemas[ch.schema_id])
                self._copy(ch)
                channel = self.channels.get(rec.channel_id)
            if channel is None:
                return  # a message before its channel: cannot be decoded, leave it out
            self.writer.add_message(channel, rec.log_time, rec.data, rec.publish_time, rec.sequence)
            rep = self.report
            if rep.messages == 0 or rec.log_time < rep.first_log_time:
                rep.first_log_time = rec.log_time
            rep.last_log_time = max(rep.last_log_time, rec.log_time)
            rep.messages += 1
            topic = self.topics[rec.channel_id]
            rep.topics[topic] = rep.topics.get(topic, 0) + 1
        elif isinstance(rec, Schema):
            if rec.id not in self.schemas:
                self.schemas[rec.id] = self.writer.register_schema(rec.name, rec.encoding, rec.data)
                self.report.schemas += 1
        elif isinstance(rec, Channel):
            if rec.id not in self.channels:
                schema = self.schemas.get(rec.schema_id, 0) if rec.schema_id else 0
                self.channels[rec.id] = self.writer.register_channel(
                    rec.topic, rec.message_encoding, schema, dict(rec.metadata)
                )
                self.topics[rec.id] = rec.topic
                self.report.channels += 1

    def _finish(self) -> None:
        assert self.writer is not None
        rep = self.report
        self.writer.add_metadata(
            RECOVERY_METADATA,
            with_checksum(
                metadata_to_mcap(
                    {
                        "source": rep.source.name,
                        "source_bytes": rep.source_bytes,
                        "salvaged_bytes": rep.salvaged_bytes,
                        "complete": rep.complete,
                        "stopped": rep.stopped,
                        "messages": rep.messages,
                        "skipped": rep.skipped,
                        "recovered_ns": time.time_ns(),
                    }
                )
            ),
        )
        self.writer.finish()  # type: ignore[no-untyped-call]  # mcap's Writer is untyped


def _all_json(values: dict[str, str]) -> bool:
    """The writer stores every session-metadata value as JSON text: one that is not was
    damaged (MCAP metadata records have no CRC)."""
    try:
        for value in values.values():
            json.loads(value)
    except ValueError:
        return False
    return True


def _summary_definitions(inp: Any, report: RecoveryReport) -> tuple[dict[int, Any], dict[int, Any]]:
    """The schemas and channels of the file's summary, by id, when it has a sound one
    (its footer's CRC checked); empty for a ``.part`` or a damaged summary."""
    from mcap.reader import SeekingReader

    from recorder.read.integrity import check_footer

    try:
        start, _why = check_footer(inp, report.source_bytes)
        if start <= 0:
            return {}, {}
        inp.seek(0)
        summary = SeekingReader(inp, record_size_limit=report.source_bytes).get_summary()
    except Exception:  # noqa: BLE001 - a summary that does not parse is simply not used
        return {}, {}
    finally:
        inp.seek(0)
    if summary is None:
        return {}, {}
    return dict(summary.schemas), dict(summary.channels)
