"""The states of a lock, one enum for every producer and reader.

``LockCore`` is in one of them, ``StepOutput``, the engine's ``EngineSnapshot`` and the
TUI carry it, and ``/lock/command`` records it (``CommandRecord.state``).  A ``StrEnum``:
its members are the same strings the files have always held, so recordings, tables and
comparisons with plain strings (a snapshot from a file, a test) are unchanged.
"""

from __future__ import annotations

from enum import StrEnum


class LockState(StrEnum):
    IDLE = "idle"  # no lock: neutral
    LOCKED = "locked"  # tracking and commanding
    #: the track, the link, the video or the disk failed: neutral, and it stays neutral
    #: until the operator locks again
    LOST = "lost"
    STOPPED = "stopped"  # e-stop or shut down: neutral
