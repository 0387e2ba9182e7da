"""The newest-frame rule: which frames a tracker slower than the camera processes.

A tracker that is busy does not queue frames: when it is free it takes the *newest* frame
that has arrived, and the frames that arrived meanwhile are skipped (never processed), so
a slow tracker falls behind by at most one frame instead of by more and more.  In terms
of stamps (integer ns, any one clock): the tracker is busy until ``busy_until``; a frame
stamped at or before ``busy_until`` has arrived by then; a frame is taken when no frame
after it has arrived by the time the tracker is free, and its update starts when both
the frame and the tracker are there, ``max(stamp, busy_until)``.

``NewestFrame`` is that rule, pure and in stream form (frames in order, each with the
stamp of the frame after it), used by the two callers that know the stamps ahead of
time: the bench's closed loop in virtual time (``replay.bench.closed_loop``, where the cost is
the charged update time) and replay's ``--pace realtime`` (``replay.runner``, where it is
the measured one).  ``schedule`` runs it over a whole sequence.  The live engine applies
the same rule with threads and real arrivals: ``lockctl.engine.plumbing.Mailbox`` keeps
only the newest decoded frame and the control loop takes it when it is free.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import NamedTuple


class NewestFrame:
    """The rule for one tracker: ``busy_until`` (ns) is when it is free again."""

    def __init__(self, free_at_ns: int) -> None:
        self.busy_until = int(free_at_ns)

    def takes(self, next_stamp_ns: int | None) -> bool:
        """Whether the tracker takes a frame, the newest so far, given the stamp of the
        frame after it (None: there is none): yes unless that one has arrived by the time
        the tracker is free (ties go to the newer frame)."""
        return next_stamp_ns is None or next_stamp_ns > self.busy_until

    def start(self, stamp_ns: int) -> int:
        """When the update of a frame taken starts: once it is there and the tracker is free."""
        return max(int(stamp_ns), self.busy_until)

    def took(self, stamp_ns: int, cost_ns: int) -> int:
        """The tracker took the frame stamped ``stamp_ns`` and its update costs ``cost_ns``:
        busy until its start plus that.  Returns the start."""
        begin = self.start(stamp_ns)
        self.busy_until = begin + int(cost_ns)
        return begin


class Taken(NamedTuple):
    frame: int  # its index in the stamps
    start_ns: int  # when its update starts


def schedule(stamps: Sequence[int], cost_ns: Sequence[int], free_at_ns: int) -> list[Taken]:
    """The frames a tracker free at ``free_at_ns`` takes of ``stamps`` (in order), the
    ``i``-th one it takes costing ``cost_ns[i]``; every other frame is skipped."""
    rule = NewestFrame(free_at_ns)
    out: list[Taken] = []
    for i, stamp in enumerate(stamps):
        following = stamps[i + 1] if i + 1 < len(stamps) else None
        if rule.takes(following):
            out.append(Taken(i, rule.took(stamp, cost_ns[len(out)])))
    return out
