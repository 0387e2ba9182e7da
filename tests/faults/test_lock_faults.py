"""`rovlock lock` when the vehicle or the disk goes away mid-session: exit 1 and a summary
that says why and names only what is really on disk (real subprocesses, real signals)."""

from __future__ import annotations

import json
import os
import resource
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

from recorder.read.reader import open_recording
from recorder.records import EventRecord
from tests.support.fault_helpers import ENV
from tests.support.wait import wait_until

LOCK = [
    sys.executable,
    "-m",
    "lockctl",
    "lock",
    "--tracker",
    "mosse",
    "--json",
    "--status-every",
    "0",
]


def _children(pid: int) -> list[tuple[int, str]]:
    """(pid, command line) of the direct children of ``pid`` (from /proc)."""
    out = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            stat = (entry / "stat").read_text()
            cmd = (entry / "cmdline").read_bytes().replace(b"\0", b" ").decode()
        except OSError:
            continue
        if int(stat.rsplit(")", 1)[1].split()[1]) == pid:
            out.append((int(entry.name), cmd))
    return out


def _start(out: Path, *extra: str, **kw: object) -> subprocess.Popen[str]:
    return subprocess.Popen(
        [*LOCK, "--out", str(out), *extra],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=ENV,
        **kw,
    )  # type: ignore[call-overload]


def test_the_simulator_killed_mid_session_is_exit_1_and_said(tmp_path: Path) -> None:
    proc = _start(tmp_path, "--duration", "60")
    assert proc.stderr is not None
    said = [proc.stderr.readline()]
    while said[-1] and not said[-1].startswith("locked on") and len(said) < 50:
        said.append(proc.stderr.readline())  # the preflight check's lines come first
    assert said[-1].startswith("locked on"), said
    sims = [pid for pid, cmd in _children(proc.pid) if "simchild" in cmd]
    assert len(sims) == 1, _children(proc.pid)
    time.sleep(1.0)
    t_kill = time.monotonic()
    os.kill(sims[0], signal.SIGKILL)  # the vehicle dies, as a real one cut off would
    out, err = proc.communicate(timeout=60)
    assert time.monotonic() - t_kill < 20  # it did not hold on for the 60 s
    assert proc.returncode == 1, err
    summary = json.loads(out)
    assert "the simulator process ended (killed by SIGKILL)" in summary["vehicle_error"]
    assert summary["file"] and Path(summary["file"]).exists()  # the recording finished
    assert "Traceback" not in err
    # the recording says so itself: an error event with the reason, and the lock's end
    with open_recording(summary["file"]) as rec:
        events = [r for r in rec.records(["/lock/event"]) if isinstance(r, EventRecord)]
    errors = [e for e in events if e.kind == "error"]
    assert errors and "the simulator process ended (killed by SIGKILL)" in errors[0].detail
    stop = [e for e in events if e.kind == "lock_stop"]
    assert len(stop) == 1 and json.loads(stop[0].detail)["reason"] == "vehicle_lost"
    assert events.index(errors[0]) < events.index(stop[0])


def _fsize_limit() -> None:
    signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # EFBIG instead of death, as a full disk
    resource.setrlimit(resource.RLIMIT_FSIZE, (400_000, 400_000))


def test_a_file_size_limit_names_the_part_that_is_kept(tmp_path: Path) -> None:
    proc = _start(tmp_path, "--duration", "8", preexec_fn=_fsize_limit)
    out, err = proc.communicate(timeout=120)
    assert proc.returncode == 1, err
    summary = json.loads(out)
    part = tmp_path / "no-disturb-s-mosse.mcap.part"
    assert summary["file"] == str(part) and part.exists()
    assert not (tmp_path / "no-disturb-s-mosse.mcap").exists()
    assert "File too large" in summary["recording_error"]
    assert f"rovlock recover {part}" in summary["recording_error"]


def test_the_folder_removed_mid_session_names_no_file(tmp_path: Path) -> None:
    folder = tmp_path / "rec"
    proc = _start(folder, "--duration", "8")
    wait_until(lambda: list(folder.glob("*.mcap.part")), 90, "the recording", poll_s=0.05)
    time.sleep(0.5)
    shutil.rmtree(folder)
    out, err = proc.communicate(timeout=120)
    assert proc.returncode == 1, err
    summary = json.loads(out)
    assert summary["file"] is None
    assert "the file is gone" in summary["recording_error"]
    assert "recover" not in summary["recording_error"]  # no advice to salvage a deleted file
