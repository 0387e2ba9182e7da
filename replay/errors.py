"""The one error class of replay."""

from __future__ import annotations


class ReplayError(Exception):
    """Bad input or failure while replaying, reporting or exporting; one line."""


class DamagedError(ReplayError):
    """A recording is damaged (a CRC or a length does not match): a fault in the data."""

    exit_code = 1
