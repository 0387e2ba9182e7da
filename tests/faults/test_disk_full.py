"""A disk that fills up while a command writes: one line, exit 1, nothing half-written left
behind and nothing earlier lost.  The disk is a small tmpfs (mounting needs root: skipped
with the reason otherwise), or a file size limit (RLIMIT_FSIZE) in the child process."""

from __future__ import annotations

import resource
import shutil
import signal
import subprocess
import sys
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest

from tests.support.export_recordings import write_recording
from tests.support.fault_helpers import ENV, one_line, rovlock


@pytest.fixture(scope="module")
def recording(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A finished recording of about 1 MB (200 frames)."""
    return write_recording(tmp_path_factory.mktemp("src"), frames=200)


@pytest.fixture
def small_disk(tmp_path: Path) -> Iterator[Callable[[int], Path]]:
    """``small_disk(kib)``: a fresh tmpfs of that size, unmounted afterwards."""
    mounts: list[Path] = []

    def mount(kib: int) -> Path:
        point = tmp_path / f"disk{len(mounts)}"
        point.mkdir()
        res = subprocess.run(
            ["mount", "-t", "tmpfs", "-o", f"size={kib}k", "tmpfs", str(point)],
            capture_output=True,
            text=True,
        )
        if res.returncode != 0:
            pytest.skip(f"cannot mount a small tmpfs here ({res.stderr.strip()}): needs root")
        mounts.append(point)
        return point

    yield mount
    for point in mounts:
        subprocess.run(["umount", "-l", str(point)], check=False)


def fill(disk: Path) -> None:
    """Leave no free block on ``disk``."""
    with open(disk / "filler", "wb", buffering=0) as f:
        try:
            while True:
                f.write(b"\0" * 4096)
        except OSError:
            pass


def tree(folder: Path) -> dict[str, bytes]:
    """Every file under ``folder`` (hidden ones too) with its content."""
    return {
        str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()
    }


def no_leftovers(folder: Path) -> None:
    names = [p.name for p in folder.rglob("*")]
    assert not [n for n in names if n.endswith((".tmp", ".part")) or n.startswith(".")], names


@pytest.mark.parametrize("target", ["rosbag1", "rosbag2", "rosbag2-sqlite3", "rerun"])
def test_export_onto_a_full_disk(target: str, recording: Path, small_disk) -> None:
    disk = small_disk(16 if target == "rerun" else 256)  # an .rrd is smaller than a bag
    res = rovlock("export", str(recording), "--to", target, "-o", str(disk))
    one_line(res, 1, "cannot write")
    assert any(w in res.stderr for w in ("No space left on device", "disk is full")), res.stderr
    assert sorted(p.name for p in disk.iterdir()) == []  # no bag, no .part, no staging folder


def _no_xfsz() -> None:
    # a process past its file size limit gets SIGXFSZ (and dies) unless it ignores it; then
    # the write fails with EFBIG, as a full disk fails with ENOSPC
    signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
    resource.setrlimit(resource.RLIMIT_FSIZE, (200_000, 200_000))


@pytest.mark.parametrize("target", ["rosbag1", "rosbag2-sqlite3"])
def test_export_past_a_file_size_limit(target: str, recording: Path, tmp_path: Path) -> None:
    res = subprocess.run(
        [
            sys.executable,
            "-m",
            "lockctl",
            "export",
            str(recording),
            "--to",
            target,
            "-o",
            str(tmp_path),
        ],
        capture_output=True,
        text=True,
        timeout=120,
        env=ENV,
        preexec_fn=_no_xfsz,
    )
    one_line(res, 1, "cannot write")
    assert list(tmp_path.iterdir()) == []


def test_recover_onto_a_full_disk(recording: Path, small_disk, tmp_path: Path) -> None:
    part = tmp_path / "no-disturb-s-csrt.mcap.part"
    shutil.copy(recording, part)
    disk = small_disk(256)
    res = rovlock("recover", str(part), "-o", str(disk / "no-disturb-s-csrt.mcap"))
    one_line(res, 1, "No space left on device")
    assert list(disk.iterdir()) == []
    assert part.read_bytes() == recording.read_bytes()  # the source untouched


def test_replay_onto_a_full_disk_keeps_the_earlier_results(recording: Path, small_disk) -> None:
    disk = small_disk(1024)
    out = disk / "results"
    args = [
        "replay",
        str(recording),
        "--trackers",
        "mosse",
        "--jobs",
        "1",
        "--no-progress",
        "--out",
        str(out),
    ]
    first = rovlock(*args)
    assert first.returncode == 0, first.stderr
    before = tree(out)
    assert "table.md" in before and "summary.csv" in before
    fill(disk)
    res = rovlock(*args)
    one_line(res, 1, "No space left on device")
    assert tree(out) == before  # the earlier results whole, no 0-byte table, no .tmp
    no_leftovers(out)


def test_report_onto_a_full_disk_keeps_the_earlier_report(recording: Path, small_disk) -> None:
    disk = small_disk(1024)
    out = disk / "results"
    first = rovlock(
        "replay",
        str(recording),
        "--trackers",
        "mosse",
        "--jobs",
        "1",
        "--no-progress",
        "--out",
        str(out),
    )
    assert first.returncode == 0, first.stderr
    before = tree(out)
    fill(disk)
    res = rovlock("report", str(out))
    one_line(res, 1, "No space left on device")
    assert tree(out) == before
    no_leftovers(out)


def test_dataset_index_onto_a_full_disk_keeps_the_earlier_index(
    recording: Path,
    small_disk,
) -> None:
    disk = small_disk(2048)
    shutil.copy(recording, disk / recording.name)
    first = rovlock("dataset", "index", str(disk))
    assert first.returncode == 0, first.stderr
    before = tree(disk)
    fill(disk)
    before["filler"] = (disk / "filler").read_bytes()
    res = rovlock("dataset", "index", str(disk))
    one_line(res, 1, "No space left on device")
    assert tree(disk) == before  # manifest, CSV, datasheet as they were; no .manifest.json.tmp
