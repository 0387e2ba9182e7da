"""The one error class of lockctl: raised for bad input and unusable state."""

from __future__ import annotations


class LockctlError(Exception):
    """Bad input or an unusable state in the live controller; one line, no traceback.

    ``status`` is the exit status ``rovlock`` gives it: 2 for bad input (the default),
    1 for a fault while working (a disk full, a vehicle gone).
    """

    def __init__(self, msg: str, *, status: int = 2) -> None:
        super().__init__(msg)
        self.status = status
