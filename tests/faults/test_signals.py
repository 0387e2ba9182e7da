"""SIGTERM and SIGHUP during `rovlock export` clean up as Ctrl-C does: no `X.bag.part`, no
`.X.ros2-sqlite3.part/` left to block the next export (a real subprocess, real signals)."""

from __future__ import annotations

import signal
import subprocess
import time
from pathlib import Path

import pytest

from tests.support.export_recordings import write_recording
from tests.support.fault_helpers import ENV, LOCKCTL_INTERRUPTIBLE, rovlock


@pytest.fixture(scope="module")
def big(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A recording that takes a moment to export (about 8 MB)."""
    return write_recording(
        tmp_path_factory.mktemp("src"), frames=550, width=1280, height=960, chunk_bytes=256 * 1024
    )


def _staging(out: Path) -> list[Path]:
    return [p for p in out.iterdir() if p.name.endswith(".part")]


@pytest.mark.parametrize(
    ("target", "sig"),
    [
        ("rosbag1", signal.SIGTERM),
        ("rosbag2-sqlite3", signal.SIGTERM),
        ("rosbag2", signal.SIGHUP),
        ("rosbag1", signal.SIGINT),
    ],
)
def test_a_signal_during_export_leaves_nothing(
    target: str, sig: int, big: Path, tmp_path: Path
) -> None:
    out = tmp_path / "bags"
    out.mkdir()
    proc = subprocess.Popen(
        [*LOCKCTL_INTERRUPTIBLE, "export", str(big), "--to", target, "-o", str(out)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=ENV,
    )
    deadline = time.monotonic() + 60
    while not _staging(out) and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.002)
    if proc.poll() is not None:
        pytest.fail(f"the export ended before the signal: {proc.communicate()}")
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=60)
    name = signal.Signals(sig).name
    # SIGINT: 130, or (rarely, when the interrupt lands in Python's own shutdown) the
    # process ends by SIGINT itself, -2: both what a shell calls "interrupted"
    assert proc.returncode in ((130, -2) if sig == signal.SIGINT else (128 + sig,)), err
    assert "Traceback" not in err and len(err.strip().splitlines()) == 1, err
    if sig != signal.SIGINT:
        assert f"stopped by {name}" in err
    assert list(out.iterdir()) == []  # no bag, no staging
    again = rovlock("export", str(big), "--to", target, "-o", str(out))  # not blocked
    assert again.returncode == 0, again.stderr
