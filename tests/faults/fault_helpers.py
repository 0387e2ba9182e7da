"""Helpers of the fault tests (not a test module)."""

from __future__ import annotations

import os
import subprocess
import sys

ENV = {**os.environ, "PYTHONUNBUFFERED": "1"}
ENV.pop("ROVLOCK_DEBUG", None)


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
