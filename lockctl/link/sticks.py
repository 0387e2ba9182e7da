"""Whether the vehicle's sticks follow rovlock's commands: evidence of another pilot.

ArduSub obeys MANUAL_CONTROL from any link of the autopilot with the GCS's sysid, and
forwards none of it between its links (measured on ArduSub SITL: a second pilot on the
autopilot's second serial port was invisible on the first while the vehicle obeyed it).
So a pilot on another port is seen only in what the vehicle reports it is applying: its
``RC_CHANNELS`` (ArduSub turns MANUAL_CONTROL into RC overrides: 3 throttle, 4 yaw,
5 forward, 6 lateral).  While rovlock has been sending neutral for ``SETTLE_NS`` those
four read 1500 whatever the joystick gain; a sample off by more than ``TOLERANCE_US`` is
someone else's command.  (SERVO_OUTPUT_RAW is not used: the thrusters also carry the
autopilot's own depth and heading holds, so they do not follow the sticks alone.)
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, NamedTuple

from lockctl.core.control import NEUTRAL

SETTLE_NS = 300_000_000  # rovlock's neutral must have reached the vehicle
TOLERANCE_US = 10  # PWM rounding; another pilot's smallest stick is 400 * gain * 0.025
CENTRE = 1500
CHANNELS = ((3, "throttle"), (4, "yaw"), (5, "forward"), (6, "lateral"))


class StickEvidence(NamedTuple):
    samples: int  # RC_CHANNELS checked while rovlock sent neutral
    foreign: int  # of those, not centred: another pilot's command
    example: str  # the first foreign one, e.g. "RC3 (throttle) 1700"


class StickWatch:
    """Fed rovlock's own commands (the link's sender) and the vehicle's RC_CHANNELS (its
    reader); :meth:`evidence` says what the samples showed."""

    def __init__(self, monotonic: Callable[[], int]) -> None:
        self._mono = monotonic
        self._neutral_since = 0  # monotonic ns since rovlock sends neutral (0: it does not)
        self.samples = 0
        self.foreign = 0
        self.example = ""

    def sent(self, cmd: tuple[int, int, int, int]) -> None:
        if tuple(cmd) != tuple(NEUTRAL):
            self._neutral_since = 0
        elif not self._neutral_since:
            self._neutral_since = self._mono()

    def rc_channels(self, msg: Any, _stamp: int = 0) -> None:
        since = self._neutral_since
        if not since or self._mono() - since < SETTLE_NS:
            return
        off = []
        for ch, what in CHANNELS:
            v = int(getattr(msg, f"chan{ch}_raw", 0) or 0)
            if v in (0, 65535):  # not present
                return
            if abs(v - CENTRE) > TOLERANCE_US:
                off.append(f"RC{ch} ({what}) {v}")
        self.samples += 1
        if off:
            self.foreign += 1
            self.example = self.example or ", ".join(off)

    def evidence(self) -> StickEvidence:
        return StickEvidence(self.samples, self.foreign, self.example)
