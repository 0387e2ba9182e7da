"""``rovlock bench --engine dask`` on a real cluster (scheduler and workers as processes,
tests/replay/dask_cluster.py): byte-identical to ``--jobs 2``; a worker killed mid-run
neither loses nor duplicates a run; no worker left: the runs are reported as not run."""

from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import time
from pathlib import Path

import pytest

from tests.support.dask_cluster import BIN, start_cluster

pytest.importorskip("distributed")

TINY = [
    "--trackers",
    "mosse,truth",
    "--objects",
    "s",
    "--disturbances",
    "with",
    "--duration",
    "3",
    "--repeats",
    "2",
]
SAME = (
    "table.md",
    "table.tex",
    "summary.csv",
    "summary.json",
    "stats.csv",
    "comparisons.csv",
    "ranking.md",
)
CLI_S = 150.0


def _files(out: Path) -> dict[str, bytes]:
    return {n: (out / n).read_bytes() for n in SAME}


def _recordings(out: Path) -> dict[str, bytes]:
    """Each recording's bytes: the seeds and costs fix every one (``update_ns`` is the
    charged cost, replay/bench/closed_loop.py), so a retried run is the same file too."""
    return {p.name: p.read_bytes() for p in sorted(out.glob("*.mcap"))}


@pytest.mark.timeout(400)
def test_dask_bench_is_identical_and_survives_a_killed_worker(tmp_path: Path) -> None:
    rovlock = str(BIN / "rovlock")
    local = subprocess.run(
        [rovlock, "bench", *TINY, "--jobs", "2", "--out", "local"],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=CLI_S,
    )
    assert local.returncode == 0, local.stderr
    with start_cluster(tmp_path / "cluster") as cluster:
        client = cluster.client
        pid_of = client.run(os.getpid)  # worker address -> its process id
        # relative --out: the engine ships it absolute (the workers run in their own folders)
        argv = [
            rovlock,
            "bench",
            *TINY,
            "--engine",
            "dask",
            "--scheduler",
            cluster.address,
            "--out",
            "dask",
        ]
        bench = subprocess.Popen(
            argv, cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
        )
        try:
            deadline = time.monotonic() + CLI_S
            victim = None
            while victim is None:  # both workers recording: kill the one that runs a task
                assert bench.poll() is None and time.monotonic() < deadline, bench.stderr
                if len(list((tmp_path / "dask").glob("*.mcap.part"))) >= 2:
                    busy = [a for a, keys in client.processing().items() if keys]
                    victim = next(
                        (p for p in cluster.procs if busy and p.pid == pid_of[busy[0]]), None
                    )
                time.sleep(0.02)  # polling files another process writes, under a deadline
            os.killpg(victim.pid, signal.SIGKILL)
            victim.wait(10)
            out, err = bench.communicate(timeout=CLI_S)
        finally:
            if bench.poll() is None:
                bench.kill()
                bench.wait(10)
    assert bench.returncode == 0, err
    dask = tmp_path / "dask"
    assert not list(dask.glob("*.part"))
    assert _files(dask) == _files(tmp_path / "local")  # byte for byte
    recordings, local_recordings = _recordings(dask), _recordings(tmp_path / "local")
    assert len(recordings) == 4 and sorted(recordings) == sorted(local_recordings)
    differ = [n for n, data in recordings.items() if data != local_recordings[n]]
    assert not differ, f"not byte-identical to --jobs 2: {differ}"  # names, not megabytes
    wall = json.loads((dask / "wall.json").read_text())
    assert wall["engine"] == "dask" and len(wall["runs"]) == 4
    assert len({r["recording"] for r in wall["runs"]}) == 4  # each run once
    retried = [r for r in wall["runs"] if r.get("retried_after_lost_attempt")]
    assert len(retried) == 1, wall["runs"]  # the killed worker's run, recorded again
    assert err.count("] with-disturb-s-") == 4  # one progress line per run


@pytest.mark.timeout(120)
def test_no_worker_left_reports_the_runs_as_not_run(tmp_path: Path) -> None:
    from replay.bench.dask_cluster import run_specs_dask
    from replay.bench.plan import plan

    args = argparse.Namespace(
        trackers="mosse",
        objects="s",
        disturbances="no",
        seeds=None,
        repeats=2,
        duration=1.0,
        jobs=1,
        gains=None,
        costs="reference",
        out=str(tmp_path / "out"),
        mode="MANUAL",
        engine="dask",
        scheduler=None,
    )
    specs, _ = plan(args)
    got: dict[int, tuple[object, BaseException | None]] = {}

    def done(i: int, outcome: object = None, error: BaseException | None = None) -> None:
        assert i not in got
        got[i] = (outcome, error)

    with start_cluster(tmp_path / "cluster", n_workers=0) as cluster:
        t0 = time.monotonic()
        run_specs_dask(
            specs, [0, 1], scheduler=cluster.address, workers=1, done=done, worker_wait_s=2.0
        )
        assert time.monotonic() - t0 < 30.0
    assert sorted(got) == [0, 1]
    for outcome, error in got.values():
        assert outcome is None and "not run: no Dask worker left for 2 s" in str(error)
    assert not (tmp_path / "out").exists() or not list((tmp_path / "out").iterdir())
