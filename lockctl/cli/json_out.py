"""Keep a command's ``--json`` stdout JSON: whatever else writes to stdout goes to stderr.

A plugin tracker may ``print`` (or its C library may write to file descriptor 1); under
``lock --json`` or ``bench --json`` that would land in front of the JSON and break every
reader of it.  ``stdout_to_stderr()`` points file descriptor 1 (and so ``print``, threads,
C code and the worker processes started meanwhile, which inherit it) at stderr while the
command works; the command prints its JSON after the block, on the real stdout again.
"""

from __future__ import annotations

import contextlib
import os
import sys
from collections.abc import Iterator


@contextlib.contextmanager
def stdout_to_stderr(enabled: bool = True) -> Iterator[None]:
    """While active, file descriptor 1 is stderr's; restored (and flushed) at the end."""
    if not enabled:
        yield
        return
    try:
        out_fd = sys.stdout.fileno()
        err_fd = sys.stderr.fileno()
    except (AttributeError, OSError, ValueError):  # not real files (a test's capture)
        yield
        return
    sys.stdout.flush()
    saved = os.dup(out_fd)
    os.dup2(err_fd, out_fd)
    try:
        yield
    finally:
        with contextlib.suppress(OSError, ValueError):
            sys.stdout.flush()  # what a plugin printed goes to stderr, not after the JSON
        os.dup2(saved, out_fd)
        os.close(saved)
