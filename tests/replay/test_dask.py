"""The Dask engine on a real cluster in other processes gives the local engine's summary.

The cluster is a ``dask scheduler`` subprocess and two ``dask worker --no-nanny``
subprocesses from this venv, on 127.0.0.1 only (dashboards included): unlike
``LocalCluster(processes=True)``, which keeps the scheduler in the test process, every
part of it is another process, reached only over TCP, as a real cluster is.  Without a
nanny each worker is exactly one process we started, so killing it by its id leaves
nothing behind.  The workers run in their own folders, not the client's: the CLI is
given relative paths, which only work if the engine ships them absolute.
"""

from __future__ import annotations

import json
import os
import shutil
import socket
import subprocess
import time
from collections.abc import Callable, Iterator
from pathlib import Path

import pandas as pd
import pytest

from replay.errors import ReplayError
from replay.executors import run_jobs
from replay.report.tables import deterministic_part
from replay.runner import Job
from tests.support.dask_cluster import BIN, Cluster, start_cluster

distributed = pytest.importorskip("distributed")

TRACKERS = "csrt,kcf,mosse,mil"
CLI_S = 60.0  # one replay through the CLI, or it is killed
# A refused or silent scheduler is given up after its 10 s connect timeout; the rest of a
# failing CLI run is start-up (pandas, OpenCV, Dask imported), which a loaded 2-core
# machine stretches to tens of seconds.  This bound only tells "gave up" from "hung" (a
# hang runs into CLI_S or the test's timeout), so it is generous.
GAVE_UP_S = 50.0


@pytest.fixture
def dask_cluster(tmp_path: Path) -> Iterator[Cluster]:
    with start_cluster(tmp_path / "cluster") as cluster:
        yield cluster


def _replay(
    args: list[str], cwd: Path, env: dict[str, str] | None = None, timeout_s: float = CLI_S
) -> tuple[subprocess.CompletedProcess, float]:
    t0 = time.monotonic()
    res = subprocess.run(
        [str(BIN / "rovlock"), "replay", *args, "--no-progress"],
        cwd=cwd,
        capture_output=True,
        text=True,
        timeout=timeout_s,
        env=env,
    )
    return res, time.monotonic() - t0


def _summary(out: Path) -> pd.DataFrame:
    return deterministic_part(pd.read_csv(out / "summary.csv"))


@pytest.mark.timeout(120)
def test_dask_cluster_in_other_processes_matches_local(
    recording: Callable[..., Path], dask_cluster: Cluster, tmp_path: Path
) -> None:
    client = dask_cluster.client
    # the scheduler and both workers are the processes we started, not this one
    pids = {p.pid for p in dask_cluster.procs}
    sched_pid = client.run_on_scheduler(os.getpid)
    worker_pids = set(client.run(os.getpid).values())
    assert sched_pid in pids and len(worker_pids) == 2 and worker_pids <= pids
    assert os.getpid() not in {sched_pid, *worker_pids}
    before = client.run(lambda dask_worker: dask_worker.state.executed_count)

    run_dir = tmp_path / "run"
    (run_dir / "recs").mkdir(parents=True)
    shutil.copy(recording("csrt", n=16), run_dir / "recs")
    shutil.copy(recording("kcf", n=16, scenario="fail", disturbance="with"), run_dir / "recs")
    common = ["recs", "--trackers", TRACKERS, "--pace", "recorded"]
    local, _ = _replay([*common, "--engine", "local", "--jobs", "1", "--out", "local"], run_dir)
    assert local.returncode == 0, local.stderr
    dask, _ = _replay(
        [*common, "--engine", "dask", "--scheduler", dask_cluster.address, "--out", "dask"], run_dir
    )
    assert dask.returncode == 0, dask.stderr

    got, want = _summary(run_dir / "dask"), _summary(run_dir / "local")
    assert len(want) == 2 * len(TRACKERS.split(","))
    pd.testing.assert_frame_equal(got, want)
    own = got[got["tracker"] == got["recorded_tracker"]]
    assert own["fidelity"].tolist() == [100.0, 100.0]
    assert bool(own[own["tracker"] == "kcf"]["fail"].iloc[0])  # the recording that failed
    meta = json.loads((run_dir / "dask" / "replay.json").read_text())
    assert meta["engine"] == "dask" and meta["scheduler"] == dask_cluster.address
    assert not meta["failed_jobs"]
    # the jobs ran on the worker processes, one task per recording x tracker
    after = client.run(lambda dask_worker: dask_worker.state.executed_count)
    assert sum(after.values()) - sum(before.values()) == len(want)

    # a worker's address answers Dask's handshake but is no scheduler: one line, exit 2
    worker = next(iter(client.scheduler_info()["workers"]))
    wrong, took = _replay(
        [*common, "--engine", "dask", "--scheduler", worker, "--out", "w"], run_dir
    )
    assert wrong.returncode == 2 and took < GAVE_UP_S, wrong.stderr
    assert wrong.stderr.strip().splitlines() == [wrong.stderr.strip()]
    assert "cannot reach the Dask scheduler" in wrong.stderr
    assert "is it a Dask scheduler?" in wrong.stderr


@pytest.mark.timeout(90)
def test_dask_without_scheduler_starts_a_local_cluster(
    recording: Callable[..., Path], tmp_path: Path
) -> None:
    # no --scheduler: the engine starts (and closes) a LocalCluster of --jobs processes
    path = str(recording("csrt", n=16))
    common = [path, "--trackers", "csrt,mosse", "--pace", "every"]
    local, _ = _replay([*common, "--jobs", "1", "--out", "local"], tmp_path)
    assert local.returncode == 0, local.stderr
    dask, _ = _replay([*common, "--engine", "dask", "--jobs", "2", "--out", "dask"], tmp_path)
    assert dask.returncode == 0, dask.stderr
    got = _summary(tmp_path / "dask")
    pd.testing.assert_frame_equal(got, _summary(tmp_path / "local"))
    assert sorted(got["tracker"]) == ["csrt", "mosse"]
    meta = json.loads((tmp_path / "dask" / "replay.json").read_text())
    assert meta["engine"] == "dask" and meta["scheduler"] is None


@pytest.fixture
def silent_port() -> Iterator[int]:
    """A port on 127.0.0.1 that accepts connections and never says a word."""
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        sock.listen(8)  # the kernel completes the connections; nobody reads or writes
        yield sock.getsockname()[1]


@pytest.mark.timeout(120)
def test_unreachable_scheduler_cli_is_one_line_exit_2(
    recording: Callable[..., Path], tmp_path: Path, silent_port: int
) -> None:
    path = recording("csrt", n=16)
    # port 9 (discard): nothing listens, every connection is refused; silent_port: a
    # connection but no Dask handshake (Client's own timeout does not bound that)
    addresses = ["tcp://127.0.0.1:9", f"tcp://127.0.0.1:{silent_port}"]
    t0 = time.monotonic()
    procs = [
        subprocess.Popen(
            [
                str(BIN / "rovlock"),
                "replay",
                str(path),
                "--trackers",
                "csrt",
                "--engine",
                "dask",
                "--scheduler",
                addr,
                "--out",
                str(tmp_path / f"out{n}"),
                "--no-progress",
            ],
            cwd=tmp_path,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        for n, addr in enumerate(addresses)
    ]
    try:
        results = [proc.communicate(timeout=CLI_S) for proc in procs]
    finally:
        for proc in procs:  # only on a timeout: kill what we started, by its id
            if proc.poll() is None:
                proc.kill()
                proc.wait(5.0)
    took = time.monotonic() - t0
    for n, (addr, proc, (_, err)) in enumerate(zip(addresses, procs, results, strict=True)):
        assert proc.returncode == 2, err
        lines = err.strip().splitlines()
        assert len(lines) == 1 and "Traceback" not in err, err
        assert lines[0].startswith(f"rovlock replay: error: cannot reach the Dask scheduler {addr}")
        assert not (tmp_path / f"out{n}" / "summary.csv").exists()
    assert "Timed out trying to connect" in results[0][1]
    assert "no answer from it as a Dask server within 11 s" in results[1][1]
    assert took < GAVE_UP_S  # bounded: 10 s for the connection and handshake, plus start-up


@pytest.mark.timeout(30)
@pytest.mark.parametrize("port", ["refused", "silent"])
def test_unreachable_scheduler_timeout_is_bounded(port: str, silent_port: int) -> None:
    address = "tcp://127.0.0.1:" + ("9" if port == "refused" else str(silent_port))
    t0 = time.monotonic()
    with pytest.raises(ReplayError, match="cannot reach the Dask scheduler") as exc:
        run_jobs([Job("x.mcap", "csrt")], engine="dask", scheduler=address, connect_timeout_s=1.0)
    assert "\n" not in str(exc.value)
    assert time.monotonic() - t0 < 8.0
