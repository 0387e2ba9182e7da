"""Helpers of the fault tests (not a test module)."""

from __future__ import annotations

import subprocess
import sys

from tests.support.cli import ENV, rovlock  # noqa: F401 - the fault tests import them here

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


def one_line(res: subprocess.CompletedProcess[str], status: int, text: str) -> None:
    """The command failed with ``status`` and exactly one line on stderr containing ``text``."""
    lines = res.stderr.strip().splitlines()
    assert res.returncode == status, (res.returncode, res.stderr)
    assert len(lines) == 1 and text in lines[0], res.stderr
    assert "Traceback" not in res.stderr and "internal error" not in res.stderr
