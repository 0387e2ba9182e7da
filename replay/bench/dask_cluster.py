"""``rovlock bench --engine dask``: every closed-loop run is one task on a Dask cluster.

The worker runs ``run_closed_loop`` on the spec as the local engine does and writes the
recording itself, to ``--out`` given as an absolute path: on a real cluster ``--out`` must
be a folder every worker reaches at the same path (shared storage: NFS, a cluster file
system); the summary row and per-frame table come back to the client, which writes the
report. Same seeds and costs: the same bytes as the local engine (each run is a pure
function of its spec; OpenCV is single-threaded in it).

A worker lost mid-run: Dask reschedules its task on another worker (up to
``distributed.scheduler.allowed-failures`` times, then the run is reported as not run:
``KilledWorker``). The lost attempt leaves ``NAME.mcap.part``; the retry removes that file
before it records the run again: it can only be the lost attempt's, since the bench
refuses to start when a planned name or its ``.part`` exists. Each run's future resolves
once, so a run is never counted twice. When no worker is left for ``worker_wait_s`` the
runs still pending are reported as not run, never silently missing. (A worker cut off by
the network but still running would write the same file as its retry: use storage that
fences lost clients, or rerun into a fresh ``--out``.)
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable, Sequence
from dataclasses import replace
from typing import Any

from replay.errors import ReplayError

WORKER_WAIT_S = 60.0
_POLL_S = 0.5


def run_bench_task(spec: Any) -> Any:
    """The task: remove a lost attempt's partial recording, then run the spec."""
    from recorder.files import part_path_for
    from replay.bench.closed_loop import run_closed_loop
    from replay.worker_heap import keep_frames_on_heap

    keep_frames_on_heap()  # the nanny's MALLOC_TRIM_THRESHOLD_ made runs 2.4x slower

    part = part_path_for(spec.path)
    retried = part.exists()
    if retried:
        part.unlink()
    outcome = run_closed_loop(spec)
    if retried:
        outcome.wall["retried_after_lost_attempt"] = True
    return outcome


def run_specs_dask(
    specs: Sequence[Any],
    order: Sequence[int],
    *,
    scheduler: str | None,
    workers: int,
    done: Callable[[int, Any, BaseException | None], None],
    connect_timeout_s: float = 10.0,
    worker_wait_s: float = WORKER_WAIT_S,
) -> None:
    """Run ``specs`` on the cluster, submitted in ``order`` (longest first, as priorities);
    ``done(i, outcome, error)`` once per spec, as each completes."""
    from distributed import wait

    from replay.executors import dask_client

    client, cluster = dask_client(scheduler, workers, connect_timeout_s)
    try:
        shipped = [replace(s, out_dir=os.path.abspath(s.out_dir)) for s in specs]
        futures = {}
        for rank, i in enumerate(order):
            fut = client.submit(
                run_bench_task,
                shipped[i],
                pure=False,
                priority=len(order) - rank,
                key=f"bench-{i}-{os.getpid()}-{time.time_ns()}",
            )
            futures[fut] = i
        pending = set(futures)
        no_workers_since: float | None = None
        while pending:
            try:
                wait(list(pending), timeout=_POLL_S, return_when="FIRST_COMPLETED")
            except TimeoutError:  # nothing finished meanwhile: look at the workers
                pass
            finished = [f for f in pending if f.done()]
            pending.difference_update(finished)
            for fut in sorted(finished, key=futures.__getitem__):
                _deliver(fut, futures[fut], done)
            if not pending:
                break
            if client.scheduler_info().get("workers"):
                no_workers_since = None
                continue
            now = time.monotonic()
            no_workers_since = no_workers_since or now
            if now - no_workers_since >= worker_wait_s:
                for fut in sorted(pending, key=futures.__getitem__):
                    fut.cancel()
                    msg = f"not run: no Dask worker left for {worker_wait_s:g} s"
                    done(futures[fut], None, ReplayError(msg))
                pending = set()
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def _deliver(fut: Any, i: int, done: Callable[[int, Any, BaseException | None], None]) -> None:
    try:
        outcome = fut.result()
    except Exception as exc:  # noqa: BLE001 - a run's error or a KilledWorker: one line
        text = f"{type(exc).__name__}: {exc}".strip().splitlines()[0]
        if type(exc).__name__ == "KilledWorker":
            text = f"not run: its workers died ({text})"
        done(i, None, ReplayError(text))
        return
    done(i, outcome, None)
