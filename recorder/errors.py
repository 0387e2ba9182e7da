"""The one error class of recorder."""

from __future__ import annotations


class RecorderError(Exception):
    """Bad input or failure while recording, inspecting or recovering; one line."""


class DamagedError(RecorderError):
    """A recording is damaged where it was read (a CRC or a length does not match)."""

    exit_code = 1  # a fault in the data, not a bad argument
