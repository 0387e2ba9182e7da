"""The session writer: records in, a crash-safe ``ros2`` MCAP file out.

Lifecycle (like mcap's ``Writer``, threaded like LeRobot's recorder)::

    with SessionWriter(path, metadata=meta, config_text=cfg) as writer:   # open()
        writer.submit(FrameRecord(...))       # never blocks; False when dropped
        ...
    # finish(): drain, close, rename NAME.mcap.part -> NAME.mcap

``submit`` only stamps the record (its MCAP ``log_time``) and puts it on a bounded queue; a
background thread converts it to a ROS 2 message, serialises CDR and writes MCAP
(``recorder.mcap_out``), so the control loop never pays for serialisation or disk.  When
the queue is full the record is dropped and counted, and a ``/lock/event`` of kind ``drop``
says so in the file.

Crash safety: the file is ``NAME.mcap.part`` until ``finish`` and is never renamed over an
existing file (``recorder.files``).  With ``next_free=True`` a name another session took
meanwhile (two locks started at once into one folder) moves this one to the next free
``-rN`` (``recorder.naming.create_part``).  Chunks are closed by size (``chunk_bytes``) and
by time (``chunk_seconds``); once per ``chunk_seconds`` the file is flushed and
``fdatasync``-ed, so a SIGKILL or a power cut loses at most about the last
``chunk_seconds``; ``rovlock recover`` salvages the rest.  That time is the wall clock's;
with ``chunk_by_log_time`` it is the records' own log time (the bench's virtual time),
so that the same records always make the same file.  The session metadata (MCAP
metadata ``rovlock.session``, checked against ``schema/session.schema.json``) and the
configuration attachment are written at ``open`` so that even a salvaged file describes
itself; ``finish`` adds a ``rovlock.stats`` metadata record (counts, drops, first and last
log time).

Disk errors (ENOSPC, EIO, a file size limit, the file or folder removed) stop the writer:
the error is stored in ``.error`` at once (and passed to ``on_error``), later ``submit``
calls return False, what was written stays recoverable (``on_disk`` says what is really
there), and ``finish`` raises it.
"""

from __future__ import annotations

import contextlib
import json
import os
import queue
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from recorder.errors import RecorderError
from recorder.files import describe, open_exclusive, part_path_for, publish
from recorder.mcap_out import (
    CONFIG_ATTACHMENT,
    SESSION_METADATA,
    STATS_METADATA,
    ClosedFile,
    McapOut,
    WriterStats,
    check_name,
    library,
)
from recorder.naming import create_part
from recorder.records import EventRecord, FrameRecord, Record

__all__ = [
    "CONFIG_ATTACHMENT",
    "SESSION_METADATA",
    "STATS_METADATA",
    "SessionWriter",
    "WriterStats",
    "publish",
]

_STOP = object()
_SMALL_RECORD_BYTES = 256  # queue accounting for records without a payload


class SessionWriter:
    """Writes one recording session; see the module docstring."""

    def __init__(
        self,
        path: str | os.PathLike[str],
        *,
        metadata: dict[str, Any],
        config_text: str = "",
        queue_size: int = 4096,
        queue_bytes: int = 256 * 1024 * 1024,
        chunk_bytes: int = 4 * 1024 * 1024,
        chunk_seconds: float = 1.0,
        clock: Callable[[], int] = time.time_ns,
        on_error: Callable[[RecorderError], None] | None = None,
        validate: bool = True,
        converter: Any = None,
        opener: Callable[[Path], Any] | None = None,
        next_free: bool = False,
        chunk_by_log_time: bool = False,
    ) -> None:
        self.path = Path(path)
        if not self.path.name.endswith(".mcap"):
            msg = f"{self.path}: a recording name must end in .mcap"
            raise RecorderError(msg)
        self.part_path = part_path_for(self.path)
        if validate:
            check_name(self.path, metadata)
        self._metadata = dict(metadata)
        self._config_text = config_text
        self._queue_size = queue_size
        self._queue_bytes = queue_bytes
        self._chunk_bytes = chunk_bytes
        self._chunk_seconds = chunk_seconds
        self._chunk_by_log = chunk_by_log_time
        self._clock = clock
        self._on_error = on_error
        self._converter = converter
        # how the .part file is created (exclusively, binary); tests inject failing files
        self._opener = opener or open_exclusive
        self._next_free = next_free
        # submit side (guarded by _lock)
        self._lock = threading.Lock()
        self._queue: queue.SimpleQueue[Any] = queue.SimpleQueue()
        self._pending = 0
        self._pending_bytes = 0
        self._last_log = 0
        self._first_log = 0
        self._drops = 0
        self._drops_by_type: dict[str, int] = {}
        self._accepting = False
        # writer side
        self._records = 0
        self._frames = 0
        self._bytes = 0
        self._error: RecorderError | None = None
        self._thread: threading.Thread | None = None
        self._fh: Any = None
        self._out: McapOut | None = None
        self._drops_reported = 0
        self._drops_report_mono = 0.0
        self._written_log = 0  # log time of the last message written
        self._chunk_open: float | None = None
        self._finished = False
        self._final: Path | None = None

    # -- lifecycle ----------------------------------------------------------------------
    def open(self) -> SessionWriter:
        """Create ``NAME.mcap.part`` exclusively, write header, metadata and config, start."""
        if self._thread is not None or self._finished:
            msg = f"{self.path.name}: the writer was opened already"
            raise RecorderError(msg)
        folder = self.path.parent
        if not folder.is_dir():
            msg = f"cannot record {self.path.name}: folder {folder} does not exist"
            raise RecorderError(msg)
        self._fh, self.path, self._metadata = create_part(
            self.path, self._metadata, opener=self._opener, next_free=self._next_free
        )
        self.part_path = part_path_for(self.path)
        try:
            if self._converter is None:
                from recorder.convert import Converter

                self._converter = Converter()
            self._out = McapOut(self._fh, chunk_bytes=self._chunk_bytes, converter=self._converter)
            self._out.start(
                library=library(),
                metadata=self._metadata,
                config_text=self._config_text,
                now=self._clock(),
            )
            self._bytes = self._fh.tell()
        except OSError as exc:
            self._close_quietly()
            self.part_path.unlink(missing_ok=True)
            msg = f"cannot record {self.path.name} in {folder}: {describe(exc)}"
            raise RecorderError(msg, status=1) from None
        self._accepting = True
        name = f"rovlock-writer-{self.path.stem}"
        self._thread = threading.Thread(target=self._run, name=name, daemon=True)
        self._thread.start()
        return self

    def submit(self, record: Record) -> bool:
        """Hand one record to the writer thread; never blocks.  False when it was dropped."""
        size = len(record.data) if isinstance(record, FrameRecord) else _SMALL_RECORD_BYTES
        with self._lock:
            if not self._accepting or (
                self._pending >= self._queue_size or self._pending_bytes + size > self._queue_bytes
            ):
                if self._thread is not None:  # before open() it is a usage error, not a drop
                    self._drops += 1
                    name = type(record).__name__
                    self._drops_by_type[name] = self._drops_by_type.get(name, 0) + 1
                    return False
                msg = f"{self.path.name}: submit() before open()"
                raise RecorderError(msg)
            log_time = self._clock()
            if log_time < self._last_log:
                log_time = self._last_log  # keep log_time non-decreasing in file order
            elif self._first_log == 0:
                self._first_log = log_time
            self._last_log = log_time
            self._pending += 1
            self._pending_bytes += size
            self._queue.put((log_time, size, record))
        return True

    def finish(self, timeout: float | None = None) -> Path:
        """Drain the queue, close the file, rename it to ``NAME.mcap``; return that path.

        Idempotent: later calls return the same path, or raise the same error again.
        """
        if not self._finished:
            self._finished = True
            if self._thread is not None:
                with self._lock:
                    self._accepting = False
                    self._queue.put(_STOP)
                self._thread.join(timeout)
                if self._thread.is_alive():
                    msg = f"{self.part_path.name}: the writer did not finish within {timeout} s"
                    self._set_error(RecorderError(msg))
                elif self._error is None:
                    self._rename()
        if self._error is not None:
            raise self._error
        if self._final is None:
            msg = f"{self.path.name}: finish() before open(); nothing was recorded"
            raise RecorderError(msg)
        return self._final

    def __enter__(self) -> SessionWriter:
        if self._thread is None:
            self.open()
        return self

    def __exit__(self, exc_type: object, exc: object, tb: object) -> None:
        try:
            self.finish()
        except RecorderError:
            if exc_type is None:
                raise

    # -- observation --------------------------------------------------------------------
    @property
    def error(self) -> RecorderError | None:
        """The disk error that stopped the writer, or None."""
        return self._error

    @property
    def stats(self) -> WriterStats:
        last, first = self._last_log, self._first_log
        return WriterStats(
            records=self._records,
            frames=self._frames,
            bytes=self._bytes,
            drops=self._drops,
            queued=self._pending,
            duration_s=(last - first) / 1e9 if first else 0.0,
        )

    @property
    def running(self) -> bool:
        return self._thread is not None and self._thread.is_alive()

    @property
    def on_disk(self) -> Path | None:
        """What of this recording is on disk now: the finished file, the ``.part`` (after an
        error: salvage it with ``rovlock recover``), or None (never created, or removed)."""
        if self._final is not None and self._final.exists():
            return self._final
        return self.part_path if self.part_path.exists() else None

    # -- writer thread ------------------------------------------------------------------
    def _run(self) -> None:
        try:
            while True:
                item = self._next_item()
                if item is _STOP:
                    break
                if item is not None:
                    log_time, size, record = item
                    with self._lock:
                        self._pending -= 1
                        self._pending_bytes -= size
                    self._write(log_time, record)
                self._housekeeping()
            self._report_drops(force=True)
            assert self._out is not None
            self._bytes = self._out.finish(self._final_stats())
        except OSError as exc:
            self._fail(RecorderError(self._disk_error(exc), status=1), exc)
        except Exception as exc:  # noqa: BLE001 - stored and re-raised by finish()
            msg = f"recording {self.part_path.name} stopped: {type(exc).__name__}: {exc}"
            self._fail(RecorderError(msg, status=1), exc)

    def _disk_error(self, exc: OSError) -> str:
        """What stopped the recording and what is left of it, as it really is on disk."""
        head = f"recording stopped, disk error on {self.part_path}: {describe(exc)}"
        if self.part_path.exists() and self._records:
            kept = kept_messages(self.part_path)
            if kept:
                return (
                    f"{head}; {kept} messages kept, salvage them with: "
                    f"rovlock recover {self.part_path}"
                )
        if self.part_path.exists():
            return f"{head}; nothing was recorded in it"
        return f"{head}; the file is gone (removed, or its folder), nothing was kept"

    def _next_item(self) -> Any:
        opened = self._chunk_open
        if opened is None or self._chunk_by_log:
            timeout = 1.0  # (by log time a chunk closes after a write, never while idle)
        else:
            timeout = opened + self._chunk_seconds - time.monotonic()
        try:
            return self._queue.get(timeout=min(max(0.0, timeout), 1.0))
        except queue.Empty:
            return None

    def _write(self, log_time: int, record: Record) -> None:
        assert self._out is not None
        frame_seq = record.seq if isinstance(record, FrameRecord) else None
        try:
            messages = self._converter.messages(record)
        except Exception as exc:  # noqa: BLE001 - one bad record must not end the session
            self._reject(log_time, record, exc)
            return
        self._out.add(messages, log_time, frame_seq)
        self._written_log = max(self._written_log, log_time)
        if self._chunk_open is None:
            self._chunk_open = self._chunk_time()
        self._records += 1
        if frame_seq is not None:
            self._frames += 1
        self._bytes = self._fh.tell()

    def _chunk_time(self) -> float:
        """Seconds on the clock chunks close by: the last log time written, or wall time."""
        return self._written_log / 1e9 if self._chunk_by_log else time.monotonic()

    def _reject(self, log_time: int, record: Record, exc: Exception) -> None:
        """A record that cannot be converted: counted as a drop and said so in the file."""
        name = type(record).__name__
        with self._lock:
            self._drops += 1
            self._drops_by_type[name] = self._drops_by_type.get(name, 0) + 1
            self._drops_reported += 1  # reported here, not again by _report_drops
            total = self._drops
        detail = {
            "dropped": 1,
            "total": total,
            "by_type": {name: 1},
            "reason": f"cannot record a {name}: {type(exc).__name__}: {exc}",
        }
        # at the rejected record's log time, so file order stays log-time order
        event = EventRecord(log_time, "drop", -1, json.dumps(detail, sort_keys=True))
        self._write(log_time, event)

    def _housekeeping(self) -> None:
        self._report_drops(force=False)
        opened = self._chunk_open
        if opened is not None and self._chunk_time() - opened >= self._chunk_seconds:
            self._flush()
            assert self._out is not None
            self._out.sync()  # a power cut then costs about a chunk; a removed file shows

    def _report_drops(self, *, force: bool) -> None:
        """A ``drop`` event when records were refused: once the queue has drained, and at
        least once per ``chunk_seconds`` under sustained overload (the queue never drains)."""
        now_mono = time.monotonic()
        with self._lock:
            drops, by_type = self._drops, dict(self._drops_by_type)
            if drops == self._drops_reported:
                return
            due = now_mono - self._drops_report_mono >= self._chunk_seconds
            if not (force or self._pending == 0 or due):
                return
        detail = {"dropped": drops - self._drops_reported, "total": drops, "by_type": by_type}
        event = EventRecord(self._clock(), "drop", -1, json.dumps(detail, sort_keys=True))
        self._drops_reported = drops
        self._drops_report_mono = now_mono
        # logged after what was written so far, so file order stays log-time order
        self._write(self._written_log or self._first_log or self._clock(), event)

    def _flush(self) -> None:
        assert self._out is not None
        self._out.flush()
        self._chunk_open = None
        self._bytes = self._fh.tell()

    # -- errors and renaming ------------------------------------------------------------
    def _fail(self, error: RecorderError, cause: BaseException) -> None:
        error.__cause__ = cause
        with self._lock:
            self._accepting = False
        self._set_error(error)
        self._close_quietly()

    def _set_error(self, error: RecorderError) -> None:
        if self._error is None:
            self._error = error
            if self._on_error is not None:
                with contextlib.suppress(Exception):  # the owner's callback must not mask it
                    self._on_error(error)

    def _close_quietly(self) -> None:
        fh, self._fh = self._fh, ClosedFile()
        with contextlib.suppress(OSError):
            fh.close()

    def _rename(self) -> None:
        try:
            publish(self.part_path, self.path)
        except RecorderError as exc:
            self._set_error(exc)
            return
        self._final = self.path

    def _final_stats(self) -> dict[str, Any]:
        st = self.stats
        return {
            "records": st.records,
            "frames": st.frames,
            "drops": st.drops,
            "drops_by_type": dict(self._drops_by_type),
            "first_log_time_ns": self._first_log,
            "last_log_time_ns": self._last_log,
            "finished_ns": self._clock(),
        }


def kept_messages(part: Path) -> int:
    """The messages ``rovlock recover`` salvages from ``part`` as it is on disk now (the
    same scan; only messages whose channel is known count): what a writer error keeps is
    what was written out whole, not what was handed to the MCAP writer."""
    from mcap.records import Channel, Message

    from recorder.read.scan import Scan

    try:
        with open(part, "rb") as fh:
            channels: set[int] = set()
            n = 0
            for rec in Scan(fh, os.fstat(fh.fileno()).st_size):
                if isinstance(rec, Channel):
                    channels.add(rec.id)
                elif isinstance(rec, Message) and rec.channel_id in channels:
                    n += 1
            return n
    except OSError:
        return 0
