"""The built, non-editable wheel: exactly rovlock's four top-level packages, every module of
them, every schema/ file as package data of rovlock_schema; and a clash over a shared
top-level name (``recorder``, ``replay``) stops ``rovlock`` with one line."""

from __future__ import annotations

import csv
import io
import os
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
TOP_LEVEL = {"lockctl", "recorder", "replay", "rovlock_schema"}
#: building takes ~10 s on a quiet machine; minutes when the disk is shared with a benchmark
WHEEL_TIMEOUT_S = 600


def _pip_wheel(out: Path, *isolation: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "--no-deps", *isolation, "-q", "-w", str(out)]
        + [str(ROOT)],
        capture_output=True,
        text=True,
        timeout=WHEEL_TIMEOUT_S - 20,
        check=False,
    )


@pytest.fixture(scope="module")
def wheel(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("wheel")
    # the venv's own setuptools when it is new enough (>= 77): no network
    proc = _pip_wheel(out, "--no-build-isolation", "--no-index")
    if proc.returncode != 0:  # a venv with an older setuptools: isolated (needs the index)
        proc = _pip_wheel(out)
    assert proc.returncode == 0, proc.stderr[-2000:]
    (built,) = out.glob("rovlock-*.whl")
    return built


def _record(wheel: Path) -> list[str]:
    """The file list of the wheel's RECORD (what pip installs)."""
    with zipfile.ZipFile(wheel) as zf:
        (name,) = [n for n in zf.namelist() if n.endswith(".dist-info/RECORD")]
        text = zf.read(name).decode()
    return [row[0] for row in csv.reader(io.StringIO(text)) if row]


@pytest.mark.timeout(WHEEL_TIMEOUT_S)
def test_wheel_installs_exactly_the_four_packages_and_all_their_modules(wheel: Path) -> None:
    files = _record(wheel)
    top = {f.split("/", 1)[0] for f in files if not f.split("/", 1)[0].endswith(".dist-info")}
    assert top == TOP_LEVEL
    # every module of the source folders is in it (a subpackage left out of pyproject's
    # list, as lockctl/engine once was, installs a rovlock that cannot start)
    expected = {
        p.relative_to(ROOT).as_posix()
        for pkg in ("lockctl", "recorder", "replay")
        for p in (ROOT / pkg).rglob("*.py")
        if "__pycache__" not in p.parts
    }
    assert expected <= set(files), sorted(expected - set(files))
    assert "lockctl/engine/engine.py" in expected


@pytest.mark.timeout(WHEEL_TIMEOUT_S)
def test_wheel_contains_schema_files(wheel: Path, tmp_path: Path) -> None:
    names = set(zipfile.ZipFile(wheel).namelist())
    expected = {
        f"rovlock_schema/{p.relative_to(ROOT / 'schema').as_posix()}"
        for p in (ROOT / "schema").rglob("*")
        if p.is_file() and p.suffix in {".msg", ".json", ".ebnf", ".regex"}
    }
    assert "rovlock_schema/foxglove_msgs/ImageAnnotations.msg" in expected
    assert "rovlock_schema/Track.msg" in expected
    assert "rovlock_schema/session.schema.json" in expected
    assert expected <= names, sorted(expected - names)
    assert "recorder/typestore.py" in names
    # installed (not editable), the schema files load through importlib.resources
    target = tmp_path / "site"
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "pip",
            "install",
            "--no-deps",
            "--no-index",
            "-q",
            "--target",
            str(target),
            str(wheel),
        ],
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    code = (
        "import recorder.typestore as t, sys; "
        "print(t._schema_root()); "
        "print(len(t.get_typestore().fielddefs['foxglove_msgs/msg/ImageAnnotations'][1]))"
    )
    proc = subprocess.run(
        [sys.executable, "-c", code],
        capture_output=True,
        text=True,
        timeout=60,
        cwd=tmp_path,
        env={"PYTHONPATH": str(target), "PATH": "/usr/bin:/bin"},
        check=False,
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    root, nfields = proc.stdout.split()
    assert root.startswith(str(target))
    assert nfields == "3"
    # and the installed rovlock starts (every package it imports is in the wheel)
    proc = _rovlock([sys.executable, "-m", "lockctl", "--help"], target, tmp_path)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert "rovlock" in proc.stdout
    # another distribution installed over rovlock's replay: no marker, one line, exit 2
    (target / "replay" / "__init__.py").write_text('"""someone else\'s replay"""\n')
    proc = _rovlock([sys.executable, "-m", "lockctl", "info", "x.mcap"], target, tmp_path)
    assert proc.returncode == 2
    assert proc.stdout == ""
    (line,) = proc.stderr.splitlines()
    assert f"the replay package in {target / 'replay'} is not rovlock's" in line
    assert "virtual environment" in line


def _rovlock(cmd: list[str], pythonpath: Path, cwd: Path) -> subprocess.CompletedProcess[str]:
    env = {**os.environ, "PYTHONPATH": str(pythonpath)}
    env.pop("ROVLOCK_DEBUG", None)
    return subprocess.run(cmd, capture_output=True, text=True, timeout=60, cwd=cwd, env=env)


@pytest.mark.parametrize("name", ["recorder", "replay"])
def test_a_foreign_package_first_on_the_path_stops_rovlock_with_one_line(
    tmp_path: Path, name: str
) -> None:
    """A folder holding another ``recorder`` (or ``replay``) first on PYTHONPATH: the
    rovlock command says which one and what to do, exit 2, no traceback, and none of the
    foreign code ran (it is found, not imported)."""
    fake = tmp_path / "other" / name
    fake.mkdir(parents=True)
    (fake / "__init__.py").write_text('raise SystemExit("the foreign package ran")\n')
    rovlock = Path(sys.executable).with_name("rovlock")
    assert rovlock.exists(), "the venv's rovlock console script"
    for cmd in ([str(rovlock), "--help"], [sys.executable, "-m", "lockctl.cli.main", "info", "x"]):
        proc = _rovlock(cmd, tmp_path / "other", tmp_path)
        assert proc.returncode == 2, (cmd, proc.stderr)
        assert proc.stdout == ""
        (line,) = proc.stderr.splitlines()
        assert line.startswith(f"rovlock: the {name} package imported from {fake} is not ")
        assert "virtual environment" in line and "Traceback" not in line
