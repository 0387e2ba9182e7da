"""The one error class of replay (a damaged recording is ``recorder.errors.DamagedError``,
re-exported here: one class, whoever reads the file)."""

from __future__ import annotations

from recorder.errors import DamagedError, RovlockError

__all__ = ["DamagedError", "ReplayError"]


class ReplayError(RovlockError):
    """Bad input or failure while replaying, reporting or exporting; one line
    (``status`` 2 for bad input, the default; 1 for a fault while working)."""
