"""Frames read and decoded ahead in a thread, so reading overlaps the tracker's work.

Reading the MCAP file and the CDR is Python work; ``cv2.imdecode``, PyAV and the
trackers' ``update`` release the GIL.  A reader thread that parses and decodes the
next few frames while the main thread runs the tracker hides most of the reading
(``perf/perf_replay.py`` measures the rest).  The frames come out in recorded
order, each with the stamp of the frame after it (what ``--pace realtime`` needs)
and its decode: H.264 frames are all decoded, in order, by one ``H264Decoder`` (a
decoder's state is the frames before); a JPEG frame only when ``wanted(seq)`` says
the tracker will need it; the caller decodes any other on demand with ``decode``.
The queue is bounded (``depth`` frames), so memory stays small on long recordings.

After a damaged part of the recording (a chunk whose CRC failed, left out), the H.264
frames up to the next keyframe would decode without their reference frames (FFmpeg
conceals from whatever it holds): they are left out too, as the damaged frames are, with
one note saying how many (``KeyframeGate``).  JPEG frames stand alone and are kept.
"""

from __future__ import annotations

import queue
import threading
from collections.abc import Callable, Iterator
from typing import Any, NamedTuple

import numpy as np

from lockctl.video.frames import FrameDecoder, frame_decoder
from recorder import records as R
from recorder.formats import FRAME_FORMATS
from replay.source import SessionLog, iter_frames_marked

_END = object()


class AheadFrame(NamedTuple):
    frame: R.FrameRecord
    next_stamp: int | None  # stamp of the next frame; None for the last one
    image: np.ndarray | None  # the decode (None: not decoded, or it decodes to nothing)
    decoded: bool  # whether ``image`` is the decode


class _Failed(NamedTuple):
    error: BaseException


def decode(fr: R.FrameRecord) -> np.ndarray | None:
    """The decode of a frame that stands alone (JPEG), as live; None if bad."""
    return frame_decoder(fr.fmt).decode(fr.data)


class _InOrder:
    """The decoders of the formats decoded in order (H.264: every frame from a keyframe,
    ``recorder.formats.FrameFormat.in_order``), one per format, made on its first frame."""

    def __init__(self) -> None:
        self._decoders: dict[str, FrameDecoder] = {}

    def decode(self, fr: R.FrameRecord) -> tuple[np.ndarray | None, bool]:
        """(picture, decoded): not decoded (None, False) for a frame that stands alone."""
        fmt = FRAME_FORMATS.get(fr.fmt)
        if fmt is None or not fmt.in_order:
            return None, False
        dec = self._decoders.get(fr.fmt)
        if dec is None:
            dec = self._decoders[fr.fmt] = frame_decoder(fr.fmt)
        return dec.decode(fr.data), True


class KeyframeGate:
    """Decides which frames of an in-order format (H.264) decode from their true
    references: none after a damaged part until the next keyframe (``take`` False:
    leave it out)."""

    def __init__(self, notes: list[str] | None) -> None:
        self.notes = notes
        self.waiting = False
        self.left_out = 0
        self._run = 0

    def take(self, fr: R.FrameRecord, after_damage: bool) -> bool:
        fmt = FRAME_FORMATS.get(fr.fmt)
        if fmt is None or not fmt.in_order:
            return True  # a frame that stands alone (JPEG) needs no reference
        if after_damage:
            self.waiting = True
        if self.waiting and not fmt.keyframe(fr.data):
            self.left_out += 1
            self._run += 1
            return False
        if self.waiting:
            self._note(fr.seq)
        self.waiting = False
        return True

    def _note(self, seq: int | None) -> None:
        if self._run and self.notes is not None:
            upto = f"the keyframe at frame {seq}" if seq is not None else "the end"
            self.notes.append(
                f"{self._run} H.264 frames after a damaged part left out up to {upto} "
                "(they would decode without their reference frames)"
            )
        self._run = 0

    def close(self) -> None:
        self._note(None)


def frames_ahead(
    log: SessionLog,
    wanted: Callable[[int], bool],
    *,
    depth: int = 8,
    notes: list[str] | None = None,
) -> Iterator[AheadFrame]:
    """The recording's frames, read and decoded ``depth`` frames ahead in a thread
    (a read error ends them, with a line in ``notes``); ``depth=0``: no thread."""
    if depth <= 0:
        yield from _in_line(log, wanted, notes)
        return
    q: queue.Queue[Any] = queue.Queue(maxsize=depth)
    stop = threading.Event()

    def put(item: Any) -> bool:
        while not stop.is_set():
            try:
                q.put(item, timeout=0.1)
                return True
            except queue.Full:
                continue
        return False

    def produce() -> None:
        frames = iter_frames_marked(log, notes)
        gate = KeyframeGate(log.notes if notes is None else notes)
        try:
            in_order = _InOrder()
            prev: tuple[R.FrameRecord, np.ndarray | None, bool] | None = None
            for fr, after in frames:
                if not gate.take(fr, after):
                    continue
                img, done = in_order.decode(fr)
                if not done and wanted(fr.seq):
                    img, done = decode(fr), True
                if prev is not None and not put(AheadFrame(prev[0], fr.stamp_ns, prev[1], prev[2])):
                    return
                prev = (fr, img, done)
            gate.close()
            if prev is not None and not put(AheadFrame(prev[0], None, prev[1], prev[2])):
                return
            put(_END)
        except BaseException as exc:  # noqa: BLE001 - handed to the consumer, raised there
            put(_Failed(exc))
        finally:
            frames.close()

    thread = threading.Thread(target=produce, name="rovlock-replay-reader", daemon=True)
    thread.start()
    try:
        while True:
            item = q.get()
            if item is _END:
                return
            if isinstance(item, _Failed):
                raise item.error
            yield item
    finally:
        stop.set()
        thread.join(timeout=10.0)


def _in_line(
    log: SessionLog, wanted: Callable[[int], bool], notes: list[str] | None
) -> Iterator[AheadFrame]:
    """The same frames without a thread: H.264 decoded in order, JPEG left to the caller."""
    in_order = _InOrder()
    prev: tuple[R.FrameRecord, np.ndarray | None, bool] | None = None
    gate = KeyframeGate(log.notes if notes is None else notes)
    for fr, after in iter_frames_marked(log, notes):
        if not gate.take(fr, after):
            continue
        img, done = in_order.decode(fr)
        if prev is not None:
            yield AheadFrame(prev[0], fr.stamp_ns, prev[1], prev[2])
        prev = (fr, img, done)
    gate.close()
    if prev is not None:
        yield AheadFrame(prev[0], None, prev[1], prev[2])
