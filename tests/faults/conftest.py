"""The fault tests drive ``rovlock`` as a user does: real subprocesses, real files, real
pipes, signals and filesystems; the recordings come from tests/export's helpers."""

from __future__ import annotations
