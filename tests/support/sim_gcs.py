"""Ground-station helpers of the simulator tests (not a test module): wait for a MAVLink
message with a deadline, send a COMMAND_LONG and wait for its ACK."""

from __future__ import annotations

import time
from collections.abc import Callable

from pymavlink import mavutil


def wait_msg(
    gcs: mavutil.mavfile,
    kind: str | list[str],
    timeout: float = 3.0,
    cond: Callable[[object], bool] | None = None,
):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        m = gcs.recv_match(type=kind, blocking=True, timeout=max(0.01, deadline - time.monotonic()))
        if m is not None and (cond is None or cond(m)):
            return m
    return None


def command(gcs: mavutil.mavfile, cmd: int, *params: float) -> int | None:
    """COMMAND_LONG to system 1 component 1; the ACK's result, None when none came."""
    gcs.mav.command_long_send(1, 1, cmd, 0, *(list(params) + [0.0] * (7 - len(params))))
    ack = wait_msg(gcs, "COMMAND_ACK", cond=lambda m: m.command == cmd)
    return None if ack is None else int(ack.result)
