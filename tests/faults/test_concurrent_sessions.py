"""Sessions started at the same moment into one folder each get their own -rN: choosing
the name and creating the file are one atomic step (recorder.naming.create_part)."""

from __future__ import annotations

import json
import subprocess
import sys
import threading
from pathlib import Path

import pytest

from recorder.errors import RecorderError
from recorder.naming import next_free_path
from recorder.read.reader import open_recording
from recorder.writer import SessionWriter
from tests.support.fault_helpers import ENV
from tests.support.writer_fixtures import sample_metadata


def _start_together(folder: Path, n: int, *, next_free: bool) -> list[object]:
    """n threads choose the next free name and open a writer on it at the same instant."""
    barrier = threading.Barrier(n)
    got: list[object] = [None] * n

    def one(i: int) -> None:
        path = next_free_path(folder, "no", "s", "csrt")  # all see the same free name
        barrier.wait()
        try:
            w = SessionWriter(path, metadata=sample_metadata(path.name), next_free=next_free)
            got[i] = w.open()
        except RecorderError as exc:
            got[i] = exc

    threads = [threading.Thread(target=one, args=(i,)) for i in range(n)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(30)
    return got


def test_without_next_free_the_race_is_a_refusal(tmp_path: Path) -> None:
    """What `rovlock lock` did before: the second session failed, recording nothing."""
    got = _start_together(tmp_path, 3, next_free=False)
    errors = [g for g in got if isinstance(g, RecorderError)]
    assert len(errors) == 2 and all("exists already" in str(e) for e in errors)
    for g in got:
        if isinstance(g, SessionWriter):
            g.finish()


def test_sessions_started_together_get_distinct_repeats(tmp_path: Path) -> None:
    got = _start_together(tmp_path, 4, next_free=True)
    assert all(isinstance(g, SessionWriter) for g in got), got
    finals = sorted(g.finish().name for g in got)  # type: ignore[union-attr]
    assert finals == [
        "no-disturb-s-csrt-r2.mcap",
        "no-disturb-s-csrt-r3.mcap",
        "no-disturb-s-csrt-r4.mcap",
        "no-disturb-s-csrt.mcap",
    ]
    for name in finals:  # each file's metadata says its own name and repeat
        with open_recording(tmp_path / name) as rec:
            acq = rec.metadata["acquisition"]
        assert acq["name"] == name
        assert acq["repeat"] == (int(name.split("-r")[1][:-5]) if "-r" in name else 1)


def test_a_name_finished_between_choice_and_creation_moves_on(tmp_path: Path) -> None:
    first = tmp_path / "no-disturb-s-csrt.mcap"
    chosen = next_free_path(tmp_path, "no", "s", "csrt")
    SessionWriter(first, metadata=sample_metadata(first.name)).open().finish()
    w = SessionWriter(chosen, metadata=sample_metadata(chosen.name), next_free=True).open()
    assert w.finish().name == "no-disturb-s-csrt-r2.mcap"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["no-disturb-s-csrt-r2.mcap", first.name]


@pytest.mark.timeout(240)
def test_three_rovlock_lock_sessions_into_one_folder(tmp_path: Path) -> None:
    """Real parallel `rovlock lock` processes, same experiment, same folder."""
    cmd = [
        sys.executable,
        "-m",
        "lockctl",
        "lock",
        "--tracker",
        "mosse",
        "--duration",
        "1.5",
        "--out",
        str(tmp_path),
        "--json",
        "--status-every",
        "0",
    ]
    procs = [
        subprocess.Popen(
            [*cmd, "--seed", str(i)],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
            env=ENV,
        )
        for i in range(3)
    ]
    outs = [p.communicate(timeout=200) for p in procs]
    for p, (_, err) in zip(procs, outs, strict=True):
        assert p.returncode == 0, err
    files = sorted(json.loads(out)["file"] for out, _ in outs)
    assert len(set(files)) == 3
    names = sorted(p.name for p in tmp_path.iterdir())
    assert names == [
        "no-disturb-s-mosse-r2.mcap",
        "no-disturb-s-mosse-r3.mcap",
        "no-disturb-s-mosse.mcap",
    ]
