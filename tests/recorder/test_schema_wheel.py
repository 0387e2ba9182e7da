"""A built, non-editable wheel ships every schema/ file as package data of rovlock_schema."""

from __future__ import annotations

import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.timeout(240)
def test_wheel_contains_schema_files(tmp_path: Path) -> None:
    out = tmp_path / "wheel"
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "pip",
            "wheel",
            "--no-deps",
            "--no-build-isolation",
            "-q",
            "-w",
            str(out),
            str(ROOT),
        ],
        capture_output=True,
        text=True,
        timeout=230,
        check=False,
    )
    if proc.returncode != 0:  # no setuptools in the venv: build isolated (needs the index)
        proc = subprocess.run(
            [sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", str(out), str(ROOT)],
            capture_output=True,
            text=True,
            timeout=230,
            check=False,
        )
    assert proc.returncode == 0, proc.stderr[-2000:]
    (wheel,) = out.glob("rovlock-*.whl")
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
