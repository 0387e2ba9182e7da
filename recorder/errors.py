"""The error root of rovlock and recorder's own errors.

``RovlockError`` is the one root (it lives here, in the bottom layer, so every package
can subclass it): each package has one subclass (``recorder.errors.RecorderError``,
``lockctl.errors.LockctlError``, ``replay.errors.ReplayError``), and ``DamagedError`` is
the one error for a damaged recording, whoever reads it.  The CLI prints any of them as
one line and exits with its ``status``.
"""

from __future__ import annotations


class RovlockError(Exception):
    """Bad input or an unusable state; one line, no traceback.

    ``status`` is the exit status ``rovlock`` gives it: 2 for bad input (the default),
    1 for a fault while working (a disk full, a vehicle gone, a damaged file).
    """

    def __init__(self, msg: str, *, status: int = 2) -> None:
        super().__init__(msg)
        self.status = status


class RecorderError(RovlockError):
    """Bad input or failure while recording, inspecting or recovering."""


class DamagedError(RecorderError):
    """A recording is damaged (a CRC or a length does not match): a fault in the data,
    exit status 1."""

    def __init__(self, msg: str, *, status: int = 1) -> None:
        super().__init__(msg, status=status)
