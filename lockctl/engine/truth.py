"""The simulator's truth of recorded frames, asked for off the video thread.

``/sim/truth`` for a frame is an RPC to the simulator's process (``SimBridge.
truth_record``, which waits up to 5 s for an answer).  Asked on the video thread, or
inside ``start_lock`` under the core lock, a slow simulator would stall the frames, the
lock and the stop.  ``TruthWorker`` asks on a thread of its own: the recorder hands it
(recording, frame) pairs, never waiting, and it submits each answer to that recording.

- the queue is bounded (``QUEUE_FRAMES``): when the simulator cannot keep up, a frame's
  truth is left out, never the frame, and the recording says how many (``truth_missing``
  in its ``video_counters`` event);
- ``drain(rec)`` waits, for at most ``DRAIN_S``, for the truth of the frames already
  handed in, so a normal stop keeps every frame's truth and a dead simulator delays the
  end of a recording by that much at most (neutral went out before, as on every stop);
- a simulator that is gone (LockctlError) costs the truth of the frame, nothing else.
"""

from __future__ import annotations

import queue
import threading
import time
from collections.abc import Callable

from lockctl.errors import LockctlError
from lockctl.video.frames import VideoFrame
from recorder.records import Record

QUEUE_FRAMES = 1200  # 40 s at 30 fps: the GOP handed in at a lock start fits
DRAIN_S = 0.5


class TruthTarget:
    """What the worker submits to: a recording, with its count of missing truths."""

    def __init__(self, submit: Callable[[Record], object]) -> None:
        self.submit = submit
        self.pending = 0
        self.missing = 0
        self.closed = False


class TruthWorker:
    def __init__(
        self, truth: Callable[[VideoFrame], Record], *, maxsize: int = QUEUE_FRAMES
    ) -> None:
        self._truth = truth
        self._queue: queue.Queue[tuple[TruthTarget, VideoFrame] | None] = queue.Queue(maxsize)
        self._cond = threading.Condition()
        self._thread = threading.Thread(target=self._run, name="sim-truth", daemon=True)
        self._thread.start()

    def put(self, target: TruthTarget, vf: VideoFrame) -> None:
        """Ask for ``vf``'s truth for ``target``; never blocks (a full queue: missing)."""
        with self._cond:
            if target.closed:
                return
            target.pending += 1
        try:
            self._queue.put_nowait((target, vf))
        except queue.Full:
            with self._cond:
                target.pending -= 1
                target.missing += 1
                self._cond.notify_all()

    def drain(self, target: TruthTarget, timeout_s: float = DRAIN_S) -> None:
        """Wait (at most ``timeout_s``) for the truths handed in for ``target``, then close
        it: what is still pending is counted missing and never submitted."""
        deadline = time.monotonic() + timeout_s
        with self._cond:
            while target.pending > 0:
                left = deadline - time.monotonic()
                if left <= 0:
                    break
                self._cond.wait(left)
            target.missing += target.pending
            target.pending = 0
            target.closed = True

    def close(self) -> None:
        """End the thread (it may be inside a call to a simulator that hangs: not waited
        for longer than a moment; it is a daemon)."""
        try:
            self._queue.put_nowait(None)
        except queue.Full:
            pass
        self._thread.join(timeout=0.2)

    def _run(self) -> None:
        while True:
            item = self._queue.get()
            if item is None:
                return
            target, vf = item
            with self._cond:
                if target.closed:
                    continue
            try:
                record: Record | None = self._truth(vf)
            except LockctlError:
                record = None  # the simulator is gone: the frame is kept, its truth is not
            with self._cond:
                if target.closed:
                    continue
                if record is None:
                    target.missing += 1
                else:
                    target.submit(record)
                target.pending -= 1
                self._cond.notify_all()
