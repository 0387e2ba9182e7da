"""The fault tests drive ``rovlock`` as a user does: real subprocesses, real files, real
pipes, signals and filesystems; the recordings come from tests/export's helpers."""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "export"))
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "engine"))
