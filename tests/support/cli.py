"""The ``rovlock`` command as the tests run it: in a subprocess of this venv's Python
(``python -m lockctl``), unbuffered, its output captured as text."""

from __future__ import annotations

import os
import subprocess
import sys
from typing import Any

#: unbuffered, so a subprocess's lines arrive as it prints them; no debug tracebacks
ENV = {**os.environ, "PYTHONUNBUFFERED": "1"}
ENV.pop("ROVLOCK_DEBUG", None)


def rovlock_argv(*args: str) -> list[str]:
    """The argv of ``rovlock ARGS`` (for a Popen the test drives itself)."""
    return [sys.executable, "-m", "lockctl", *args]


def rovlock(*args: str, timeout: float = 120, **kw: Any) -> subprocess.CompletedProcess[str]:
    """``rovlock ARGS`` run to its end, output captured as text."""
    options: dict[str, Any] = {"env": ENV, **kw}
    return subprocess.run(
        rovlock_argv(*args), capture_output=True, text=True, timeout=timeout, **options
    )
