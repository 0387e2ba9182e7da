"""What the engine's collaborators share: the frame mailbox, the thrust output, the
attitude history and the latency statistics.  Small, thread-safe where they must be."""

from __future__ import annotations

import threading
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import NamedTuple

from lockctl.core.control import NEUTRAL, ManualControl
from lockctl.core.lock_core import pick_attitude
from lockctl.link.vehicle import VehicleLink
from lockctl.video.frames import VideoFrame
from recorder.records import ImuRecord


class Mailbox:
    """The one-slot mailbox of the newest-frame policy: the video pump overwrites the slot
    with every decoded frame, the control loop takes whatever is newest when it is free,
    so a slow tracker skips frames instead of falling behind.

    This is the threaded form of the rule in ``lockctl.core.newest_frame`` (which the bench's
    closed loop and replay's ``--pace realtime`` apply to known stamps): live, the stamps
    of later frames are not known ahead, so the rule is applied by arrival itself, the
    slot holding the newest frame that has arrived when the loop is free.

    ``latest`` is the newest decoded frame whether taken or not (for the UI and for a
    lock); ``last_arrival_ns`` its monotonic arrival (0 before any: the watchdog's clock).
    """

    def __init__(self) -> None:
        self._cond = threading.Condition()
        self._slot: VideoFrame | None = None
        self.latest: VideoFrame | None = None
        self.last_arrival_ns = 0

    def post(self, vf: VideoFrame) -> None:
        self.last_arrival_ns = vf.arrival_ns
        self.latest = vf
        with self._cond:
            self._slot = vf
            self._cond.notify_all()

    def take(self, timeout_s: float) -> VideoFrame | None:
        """The newest untaken frame, waiting up to ``timeout_s`` for one (None: none came)."""
        with self._cond:
            if self._slot is None:
                self._cond.wait(timeout_s)
            vf, self._slot = self._slot, None
        return vf

    def wake(self) -> None:
        """Wake a waiting ``take`` at once (shutdown)."""
        with self._cond:
            self._cond.notify_all()


class Thruster:
    """The one way thrust leaves the engine: MANUAL_CONTROL through the link (set once
    it is open).  ``halted`` (e-stop, close) sends only neutral until the next lock;
    so does ``failsafe`` (set by the watchdog's own thread the moment a failsafe fires,
    before it can record the failure: a tracker update still under way cannot then send
    its command)."""

    def __init__(self, mono: Callable[[], int]) -> None:
        self._mono = mono
        self.link: VehicleLink | None = None
        self.halted = False
        self.failsafe = ""  # "" or the failsafe that holds neutral until the next lock

    def neutral(self) -> int:
        """Send neutral; the monotonic send time."""
        if self.link is None:
            return self._mono()
        return self.link.send_manual(*NEUTRAL)

    def send(self, command: ManualControl) -> int:
        """Send ``command`` (neutral while halted); the monotonic send time."""
        if self.halted or self.failsafe or self.link is None:
            return self.neutral()
        return self.link.send_manual(*command)


class Attitudes:
    """The vehicle's recent ATTITUDE messages, to pick the one for a frame: added by the
    link's reader thread, picked by the control thread on its way to the command."""

    def __init__(self, keep: int = 200) -> None:
        if keep < 2:
            msg = f"keep {keep} attitudes: at least 2"
            raise ValueError(msg)
        self._atts: deque[ImuRecord] = deque(maxlen=keep)
        self._lock = threading.Lock()
        self._descents = 0  # neighbours in the window whose stamps go backwards

    def add(self, att: ImuRecord) -> None:
        with self._lock:
            atts = self._atts
            if len(atts) == atts.maxlen and atts[0].stamp_ns > atts[1].stamp_ns:
                self._descents -= 1  # the oldest pair leaves with the oldest
            if atts and att.stamp_ns < atts[-1].stamp_ns:
                self._descents += 1
            atts.append(att)

    def for_frame(self, vf: VideoFrame) -> ImuRecord | None:
        """``pick_attitude`` of the window.  While the stamps are in order (one vehicle
        clock: always, but for a reboot) that is the newest at or before the frame, found
        from the newest end a few entries in, not by copying and scanning the whole
        window (~20 us of the frame-to-command path, measured at 200)."""
        with self._lock:
            if self._descents:
                return pick_attitude(list(self._atts), vf.stamp_ns)
            for att in reversed(self._atts):
                if att.stamp_ns <= vf.stamp_ns:
                    return att
            return self._atts[0] if self._atts else None


class Timing(NamedTuple):
    """One processed frame, monotonic ns: arrival -> MANUAL_CONTROL sent (total), the
    tracker's update, the wait for the previous update to end, the engine's own added
    time (total - update - wait)."""

    total_ns: int
    update_ns: int
    wait_ns: int
    added_ns: int


@dataclass
class Stats:
    processed: deque[int] = field(default_factory=lambda: deque(maxlen=120))  # mono of each
    timings: deque[Timing] = field(default_factory=lambda: deque(maxlen=5000))
    busy_until: int = 0  # mono when the last step (or lock) ended
    frames: int = 0  # received
    steps: int = 0  # processed

    def step(self, arrival_ns: int, sent_ns: int, update_ns: int, now_ns: int) -> None:
        total = sent_ns - arrival_ns
        wait = max(0, self.busy_until - arrival_ns)
        self.timings.append(Timing(total, update_ns, wait, total - update_ns - wait))
        self.processed.append(now_ns)
        self.steps += 1
