"""The example plugin as an installed distribution, plus faulty module:attribute trackers.

``site`` is a folder like site-packages: the example's package (examples/rovlock-ncc) and
its ``.dist-info`` with the METADATA and entry_points.txt that pip writes from its
pyproject.toml (read here, so the test follows the example), and a distribution whose
entry point cannot be imported.  ``plugin_env`` puts it and tests/plugins on sys.path and
PYTHONPATH, so this process, subprocesses, process pools and Dask workers all find them
through importlib.metadata, as they would find a pip-installed plugin.
"""

from __future__ import annotations

import importlib
import os
import shutil
import tomllib
from collections.abc import Iterator
from pathlib import Path

import pytest

from lockctl.trackers.registry import forget

ROOT = Path(__file__).resolve().parents[2]
EXAMPLE = ROOT / "examples" / "rovlock-ncc"
HERE = Path(__file__).resolve().parent


def _dist_info(site: Path, name: str, version: str, eps: dict[str, str]) -> None:
    info = site / f"{name.replace('-', '_')}-{version}.dist-info"
    info.mkdir()
    (info / "METADATA").write_text(
        f"Metadata-Version: 2.1\nName: {name}\nVersion: {version}\n", encoding="utf-8"
    )
    lines = ["[rovlock.trackers]", *(f"{k} = {v}" for k, v in eps.items())]
    (info / "entry_points.txt").write_text("\n".join(lines) + "\n", encoding="utf-8")


@pytest.fixture(scope="session")
def site(tmp_path_factory: pytest.TempPathFactory) -> Path:
    site = tmp_path_factory.mktemp("site")
    project = tomllib.loads((EXAMPLE / "pyproject.toml").read_text(encoding="utf-8"))["project"]
    shutil.copytree(
        EXAMPLE / "rovlock_ncc", site / "rovlock_ncc", ignore=shutil.ignore_patterns("__pycache__")
    )
    _dist_info(
        site, project["name"], project["version"], project["entry-points"]["rovlock.trackers"]
    )
    _dist_info(site, "rovlock-broken", "0.0.1", {"broken": "rovlock_missing_module:Factory"})
    return site


@pytest.fixture
def plugin_env(site: Path, monkeypatch: pytest.MonkeyPatch) -> Iterator[dict[str, str]]:
    monkeypatch.syspath_prepend(str(HERE))
    monkeypatch.syspath_prepend(str(site))
    importlib.invalidate_caches()
    path = os.pathsep.join([str(site), str(HERE), os.environ.get("PYTHONPATH", "")])
    monkeypatch.setenv("PYTHONPATH", path.rstrip(os.pathsep))
    yield {**os.environ, "PYTHONUNBUFFERED": "1"}
    forget()  # the plugins leave with the folders: later tests in this process see none
