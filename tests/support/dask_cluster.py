"""A real Dask cluster for the tests: a ``dask scheduler`` subprocess and ``dask worker
--no-nanny`` subprocesses from this venv, on 127.0.0.1 only (dashboards included). Every
part is another process reached over TCP, as a real cluster; without a nanny each worker
is exactly one process we started, so killing it by its id leaves nothing behind."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import pytest

BIN = Path(sys.executable).parent
START_S = 30.0  # scheduler and workers up, or the fixture fails


class Cluster:
    def __init__(self, address: str, procs: list[subprocess.Popen], client: object) -> None:
        self.address, self.procs, self.client = address, procs, client


def _spawn(args: list[str], cwd: Path, log: Path) -> subprocess.Popen:
    with log.open("wb") as fh:  # the child keeps its own copy of the descriptor
        return subprocess.Popen(  # its own session: its group is ours to kill
            args, cwd=cwd, stdout=fh, stderr=subprocess.STDOUT, start_new_session=True
        )


def _stop(procs: list[subprocess.Popen]) -> None:
    """SIGTERM, a bounded wait, then SIGKILL (a worker without a nanny can hang on TERM)."""
    for proc in procs:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGTERM)
    deadline = time.monotonic() + 3.0
    for proc in procs:
        try:
            proc.wait(max(0.1, deadline - time.monotonic()))
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait(5.0)


def _logs(folder: Path) -> str:
    return "\n".join(f"--- {p.name}\n{p.read_text()[-1500:]}" for p in folder.glob("*.log"))


@contextmanager
def start_cluster(folder: Path, n_workers: int = 2) -> Iterator[Cluster]:
    """The scheduler and ``n_workers`` workers (w1, w2, ...), torn down on exit."""
    import distributed

    folder.mkdir()
    sfile = folder / "scheduler.json"
    local = ["--dashboard-address", "127.0.0.1:0"]  # else its HTTP server binds 0.0.0.0:8787
    procs: list[subprocess.Popen] = []
    client = None
    try:
        # --idle-timeout: should the test process be killed outright, the cluster ends itself
        scheduler = [
            str(BIN / "dask"),
            "scheduler",
            "--host",
            "127.0.0.1",
            "--port",
            "0",
            "--no-dashboard",
            *local,
            "--scheduler-file",
            str(sfile),
            "--idle-timeout",
            "120s",
        ]
        procs.append(_spawn(scheduler, folder, folder / "scheduler.log"))
        for n in range(1, n_workers + 1):
            wdir = folder / f"w{n}"
            wdir.mkdir()
            procs.append(
                _spawn(
                    [
                        str(BIN / "dask"),
                        "worker",
                        "--scheduler-file",
                        str(sfile),
                        "--no-nanny",
                        "--nthreads",
                        "1",
                        "--host",
                        "127.0.0.1",
                        "--no-dashboard",
                        *local,
                        "--death-timeout",
                        "20s",
                        # and should the test process die mid-task (a pytest crash in CI
                        # left one running for 35 min), the worker ends itself anyway
                        "--lifetime",
                        "600s",
                        "--local-directory",
                        str(wdir),
                        "--name",
                        f"w{n}",
                    ],
                    wdir,
                    folder / f"w{n}.log",
                )
            )
        deadline = time.monotonic() + START_S
        while not (sfile.exists() and sfile.stat().st_size and "address" in sfile.read_text()):
            dead = [p.args[1] for p in procs if p.poll() is not None]
            if dead or time.monotonic() > deadline:
                pytest.fail(f"dask {dead or 'scheduler'} did not start:\n{_logs(folder)}")
            time.sleep(0.05)  # polling a file another process writes, under a deadline
        address = json.loads(sfile.read_text())["address"]
        assert address.startswith("tcp://127.0.0.1:")
        client = distributed.Client(address, timeout="10s")
        try:
            if n_workers:
                client.wait_for_workers(n_workers, timeout=max(1.0, deadline - time.monotonic()))
        except TimeoutError:
            pytest.fail(f"the dask workers did not join:\n{_logs(folder)}")
        yield Cluster(address, procs, client)
    finally:
        if client is not None:
            try:  # the scheduler closes its workers: quicker than a signal each
                client.shutdown()
            except Exception:  # noqa: BLE001 - whatever state it is in, signals follow
                client.close(timeout=5)
        _stop(procs)
