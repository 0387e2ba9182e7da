"""Where the repository is, for the tests that start a Python of their own: run it with
``cwd=REPO`` (``python -c`` puts its working folder first on ``sys.path``) and it imports
``tests.support`` as this process does."""

from __future__ import annotations

from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
