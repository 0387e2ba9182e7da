"""The one error class of recorder."""

from __future__ import annotations


class RecorderError(Exception):
    """Bad input or failure while recording, inspecting or recovering; one line.

    ``status`` is the exit status ``rovlock`` gives it: 2 for bad input (the default),
    1 for a fault while working (a disk full, a vehicle gone).
    """

    def __init__(self, msg: str, *, status: int = 2) -> None:
        super().__init__(msg)
        self.status = status


class DamagedError(RecorderError):
    """A recording is damaged (a CRC or a length does not match): a fault in the data,
    exit status 1."""

    def __init__(self, msg: str, *, status: int = 1) -> None:
        super().__init__(msg, status=status)
