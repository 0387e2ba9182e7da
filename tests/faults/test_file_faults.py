"""File-system faults through the real ``rovlock`` (subprocesses, real files; issue 28,
"Files"): ``export`` into a read-only file system (a tmpfs remounted read-only when this
runs as root, else a folder chmod'ed 0555), names that are not UTF-8 in ``dataset index``,
``replay`` and ``bench --out``, ``export --to rerun --salvage`` of a damaged recording,
and ``dataset check`` of a hand-edited manifest and croissant.json."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
from collections.abc import Iterator
from pathlib import Path

import pytest
from rerun.chunk import RrdReader

from recorder.read.reader import open_recording
from tests.support.bench_argv import one_run
from tests.support.damage import chunks, flipped, make_clean
from tests.support.export_recordings import write_recording
from tests.support.fault_helpers import one_line, rovlock

TARGETS = {"rosbag1": "x.bag", "rosbag2": "x.ros2", "rosbag2-sqlite3": "x.db3", "rerun": "x.rrd"}
BAD = os.fsdecode(b"\xff\xfe")  # a name that is not UTF-8 (surrogate-escaped here)


@pytest.fixture(scope="module")
def rec(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return write_recording(tmp_path_factory.mktemp("src"), frames=30)


@pytest.fixture
def read_only(rec: Path, tmp_path: Path) -> Iterator[Path]:
    """A folder on a read-only file system holding a copy of ``rec``: a tmpfs remounted
    read-only (root), else a folder with mode 0555 (a non-root user cannot write there)."""
    ro = tmp_path / "ro"
    ro.mkdir()
    if os.geteuid() == 0:
        mounted = subprocess.run(
            ["mount", "-t", "tmpfs", "-o", "size=8m", "tmpfs", str(ro)], capture_output=True
        )
        if mounted.returncode != 0:  # no CAP_SYS_ADMIN: and root ignores a folder's mode
            pytest.skip(f"cannot mount a tmpfs here: {mounted.stderr.decode().strip()}")
        try:
            shutil.copy(rec, ro / rec.name)
            subprocess.run(["mount", "-o", "remount,ro", str(ro)], check=True)
            yield ro
        finally:
            subprocess.run(["umount", str(ro)], check=False)
        return
    shutil.copy(rec, ro / rec.name)
    ro.chmod(0o555)
    try:
        yield ro
    finally:
        ro.chmod(0o755)


@pytest.mark.parametrize("target", sorted(TARGETS))
def test_export_to_a_read_only_file_system_is_one_line(target, rec, read_only) -> None:
    before = sorted(p.name for p in read_only.iterdir())
    for args in (
        ["-o", str(read_only / TARGETS[target])],  # a file there
        ["-o", str(read_only)],  # into the folder
        [],  # beside the recording, which is on the read-only file system
    ):
        src = rec if args else read_only / rec.name
        res = rovlock("export", str(src), "--to", target, *args)
        one_line(res, 2, f"cannot write into {read_only}")
        assert sorted(p.name for p in read_only.iterdir()) == before


def test_names_that_are_not_utf8_are_one_line_and_write_nothing(rec, tmp_path) -> None:
    ds = tmp_path / "ds"
    ds.mkdir()
    shutil.copy(rec, ds / rec.name)
    shutil.copy(rec, ds / f"no-disturb-s-kcf-{BAD}.mcap")
    res = rovlock("dataset", "index", str(ds))
    one_line(res, 2, "no-disturb-s-kcf-\\xff\\xfe.mcap has a name that is not UTF-8")
    assert "rename it" in res.stderr
    assert len(list(ds.iterdir())) == 2  # no manifest, no datasheet
    out = tmp_path / "res"
    res = rovlock("replay", str(ds), "--trackers", "kcf", "--jobs", "1", "--out", str(out))
    one_line(res, 2, "not UTF-8")
    assert not out.exists()  # not even an empty frames/
    (ds / f"no-disturb-s-kcf-{BAD}.mcap").unlink()
    res = rovlock("replay", str(ds), "--trackers", "kcf", "--jobs", "1", "--out", str(ds / BAD))
    one_line(res, 2, "the results folder")
    bench = tmp_path / f"b{BAD}"
    res = rovlock(*one_run(bench))
    one_line(res, 2, "the bench folder")
    assert not bench.exists()  # nothing run, no recording, no costs.json


def test_export_to_rerun_honours_salvage(tmp_path: Path) -> None:
    src = make_clean(tmp_path, "no-disturb-s-kcf.mcap")
    cis = chunks(src)
    mid = cis[len(cis) // 2]
    broken = flipped(src, tmp_path / "broken.mcap", mid.chunk_start_offset + mid.chunk_length - 100)
    out = tmp_path / "x.rrd"
    res = rovlock("export", str(broken), "--to", "rerun", "-o", str(out))
    assert res.returncode == 1 and "--salvage exports what is intact" in res.stderr
    assert not out.exists()
    res = rovlock("export", str(broken), "--to", "rerun", "-o", str(out), "--salvage")
    assert res.returncode == 0, res.stderr
    assert f"skipped damaged chunk {len(cis) // 2} at byte" in res.stdout
    with open_recording(src) as r:
        whole = sum(1 for m in r.raw() if m.topic == "/camera/image/compressed")
    frames = [
        c for c in RrdReader(out).stream() if not c.is_static and c.entity_path == "/camera/image"
    ]
    got = sum(c.to_record_batch().num_rows for c in frames)
    assert 0 < got < whole  # the intact frames, without the damaged chunk's


def _dataset(rec: Path, tmp_path: Path) -> Path:
    ds = tmp_path / "ds"
    ds.mkdir()
    shutil.copy(rec, ds / rec.name)
    res = rovlock("dataset", "index", str(ds))
    assert res.returncode == 0, res.stderr
    assert rovlock("dataset", "check", str(ds)).returncode == 0
    return ds


def test_dataset_check_refuses_a_duplicated_manifest_row(rec, tmp_path) -> None:
    ds = _dataset(rec, tmp_path)
    path = ds / "manifest.json"
    doc = json.loads(path.read_text())
    doc["recordings"].append(dict(doc["recordings"][0]))
    path.write_text(json.dumps(doc, indent=1))
    res = rovlock("dataset", "check", str(ds))
    assert res.returncode == 1, res.stdout
    assert f"{rec.name}: listed twice in manifest.json (identical rows)" in res.stdout


def test_dataset_check_refuses_croissant_paths_outside_the_folder(rec, tmp_path) -> None:
    ds = _dataset(rec, tmp_path)
    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)  # read, it would block: the check must not even open it
    path = ds / "croissant.json"
    doc = json.loads(path.read_text())
    template = next(f for f in doc["distribution"] if f.get("contentUrl") == rec.name)
    for url in ("/etc/shadow", "../../../../etc/passwd", "../fifo", "sub/../../fifo"):
        doc["distribution"].append({**template, "@id": url, "contentUrl": url})
    path.write_text(json.dumps(doc, indent=1))
    res = rovlock("dataset", "check", str(ds), timeout=60)
    assert res.returncode == 1, res.stdout
    assert "/etc/shadow: contentUrl is not a path relative to the dataset folder" in res.stdout
    for url in ("../../../../etc/passwd", "../fifo", "sub/../../fifo"):
        assert f"{url}: contentUrl points outside the dataset folder" in res.stdout
    assert "sha256 differs" not in res.stdout
