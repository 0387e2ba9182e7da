"""Are the ``recorder`` and ``replay`` packages imported rovlock's own?

The rovlock wheel installs four top-level packages: ``lockctl``, ``recorder``, ``replay``
and ``rovlock_schema`` (the folder names the project's layout uses; ``schema/`` ships as
``rovlock_schema``). ``recorder`` and ``replay`` are also the names of other distributions
on PyPI. Installed into one environment, two distributions that own one name overwrite each
other's files, and a folder of that name earlier on ``sys.path`` (``PYTHONPATH``, the current
folder) hides ours: either way ``rovlock`` would fail later with a confusing import error,
or run someone else's code.

So the ``rovlock`` command checks first (``foreign_package``), before it imports any
subcommand: each package must be found beside ``lockctl`` (the same distribution root) and
carry the marker ``ROVLOCK_DISTRIBUTION = "rovlock"`` in its ``__init__``. A clash is one
line and exit status 2 (docs/ARCHITECTURE.md, "Packaging"); the fix is a separate virtual
environment for rovlock.
"""

from __future__ import annotations

import importlib
import importlib.util
from pathlib import Path

#: the marker every package of the distribution carries in its ``__init__``
MARKER = "ROVLOCK_DISTRIBUTION"
DISTRIBUTION = "rovlock"
#: the top-level packages whose names other PyPI distributions also use
SHARED_NAMES = ("recorder", "replay")
FIX = "install rovlock in a virtual environment of its own (python -m venv)"


def _location(spec: importlib.machinery.ModuleSpec) -> Path | None:
    """The folder of a package as found (not imported); None when it has none."""
    if spec.origin and spec.origin not in ("namespace", "built-in", "frozen"):
        origin = Path(spec.origin)
        return origin.parent if origin.name.startswith("__init__.") else origin
    locations = list(spec.submodule_search_locations or [])
    return Path(locations[0]) if locations else None


def foreign_package() -> str | None:
    """None when ``recorder`` and ``replay`` are rovlock's own, else the one-line reason."""
    root = Path(__file__).resolve().parent.parent
    for name in SHARED_NAMES:
        try:
            spec = importlib.util.find_spec(name)  # finds it without running its code
        except (ImportError, ValueError) as exc:
            return f"the {name} package cannot be found ({exc}): reinstall rovlock"
        if spec is None:
            return f"the {name} package is missing: reinstall rovlock"
        where = _location(spec)
        if where is None or where.resolve().parent != root:
            return (
                f"the {name} package imported from {where or spec.origin} is not rovlock's "
                f"(rovlock's is in {root}): another distribution or folder uses the name; {FIX}"
            )
        try:
            module = importlib.import_module(name)
        except Exception as exc:  # noqa: BLE001 - whatever a foreign __init__ raises
            return f"the {name} package in {where} cannot be imported ({exc}); {FIX}"
        if getattr(module, MARKER, None) != DISTRIBUTION:
            return (
                f"the {name} package in {where} is not rovlock's (another distribution "
                f"installed over it); {FIX}"
            )
    return None
