"""Helpers of the fault tests (not a test module)."""

from __future__ import annotations

import os
import subprocess
import sys

ENV = {**os.environ, "PYTHONUNBUFFERED": "1"}
ENV.pop("ROVLOCK_DEBUG", None)

#: ``python -m lockctl`` with SIGINT handled as at a terminal's Ctrl-C.  A process started
#: in the background of a non-interactive shell (a CI script, ``nohup ... &``) inherits
#: SIGINT ignored, Python then installs no KeyboardInterrupt handler, and a SIGINT test
#: would see the command run to its end (exit 0) instead of being interrupted.
LOCKCTL_INTERRUPTIBLE = [
    sys.executable,
    "-c",
    "import runpy, signal; signal.signal(signal.SIGINT, signal.default_int_handler); "
    "runpy.run_module('lockctl', run_name='__main__', alter_sys=True)",
]


def rovlock(*args: str, timeout: float = 120, **kw: object) -> subprocess.CompletedProcess[str]:
    """``rovlock ARGS`` in a subprocess, output captured as text."""
    return subprocess.run(
        [sys.executable, "-m", "lockctl", *args],
        capture_output=True,
        text=True,
        timeout=timeout,
        env=ENV,
        **kw,
    )  # type: ignore[call-overload]


def one_line(res: subprocess.CompletedProcess[str], status: int, text: str) -> None:
    """The command failed with ``status`` and exactly one line on stderr containing ``text``."""
    lines = res.stderr.strip().splitlines()
    assert res.returncode == status, (res.returncode, res.stderr)
    assert len(lines) == 1 and text in lines[0], res.stderr
    assert "Traceback" not in res.stderr and "internal error" not in res.stderr
