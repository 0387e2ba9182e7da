"""The one error class of lockctl: raised for bad input and unusable state."""

from __future__ import annotations

from recorder.errors import RovlockError


class LockctlError(RovlockError):
    """Bad input or an unusable state in the live controller; one line, no traceback
    (``status`` 2 for bad input, the default; 1 for a fault while working)."""
