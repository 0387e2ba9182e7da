"""Where replay jobs run: in process, on a local process pool, or on a Dask cluster.

Every engine runs the same function, ``run_safely(job)``, on the same picklable
``Job``, so the summaries agree whichever runs them (timing columns aside).  A
worker pins OpenCV to one thread (``cv2.setNumThreads(1)``): N jobs then use N
cores without oversubscription, and the per-job speed does not depend on how many
run beside it.  The boxes do not depend on it (measured: the seven trackers are
bit-identical across thread counts once MIL is seeded).

``local`` with ``workers=1`` runs in this process (reading ahead in a thread, on the
core the job leaves free); with more, a
``ProcessPoolExecutor`` (spawned workers, no fork of a threaded process).
``dask`` connects a ``distributed.Client`` to ``scheduler`` (or starts a
``LocalCluster`` of ``workers`` processes when no address is given); the workers
must see the recordings at the same absolute paths (a shared folder): jobs go to
them with absolute paths, as a worker process does not share our working directory.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Callable, Sequence
from dataclasses import replace
from typing import Any, NamedTuple

from recorder.errors import RovlockError
from replay.errors import ReplayError
from replay.runner import READ_AHEAD, Job, RunResult, run_job

ENGINES = ("local", "dask")


class JobFailure(NamedTuple):
    job: Job
    message: str  # one line


Outcome = RunResult | JobFailure


def run_safely(
    job: Job, progress: Callable[[int], None] | None = None, read_ahead: int = 0
) -> Outcome:
    """Run a job; a known error becomes a JobFailure (one line), never a traceback.

    Workers read in line (``read_ahead=0``): their cores are busy with the other jobs,
    and a reader thread there only adds switching (measured, perf/perf_replay.py).
    """
    import cv2

    cv2.setNumThreads(1)
    try:
        return run_job(job, progress, read_ahead=read_ahead)
    except RovlockError as exc:
        return JobFailure(job, str(exc))
    except MemoryError:
        return JobFailure(job, "out of memory")


def run_on_dask_worker(job: Job) -> Outcome:
    """``run_safely`` as a Dask task: first undo the nanny's malloc setting
    (replay.worker_heap: it made frame-heavy tasks 2.4x slower)."""
    from replay.worker_heap import keep_frames_on_heap

    keep_frames_on_heap()
    return run_safely(job)


class Progress:
    """A progress bar on stderr (rich, shipped with textual); silent when not a terminal."""

    def __init__(self, total: int, label: str, enabled: bool = True) -> None:
        self._bar: Any = None
        self._task: Any = None
        if enabled and total > 0 and sys.stderr.isatty():
            from rich.console import Console
            from rich.progress import BarColumn, MofNCompleteColumn, TextColumn, TimeElapsedColumn
            from rich.progress import Progress as RichProgress

            self._bar = RichProgress(
                TextColumn("{task.description}"),
                BarColumn(),
                MofNCompleteColumn(),
                TimeElapsedColumn(),
                console=Console(stderr=True),
                transient=False,
            )
            self._bar.start()
            self._task = self._bar.add_task(label, total=total)

    def advance(self, n: int = 1, text: str | None = None) -> None:
        if self._bar is not None:
            kw = {"description": text} if text else {}
            self._bar.update(self._task, advance=n, **kw)

    def close(self) -> None:
        if self._bar is not None:
            self._bar.stop()
            self._bar = None


def _label(job: Job) -> str:
    return f"{job.path.rsplit('/', 1)[-1]} {job.tracker}"


def run_jobs(
    jobs: Sequence[Job],
    *,
    workers: int = 1,
    engine: str = "local",
    scheduler: str | None = None,
    progress: bool = True,
    on_done: Callable[[Outcome], None] | None = None,
    connect_timeout_s: float = 10.0,
    frames: Sequence[int] | None = None,
) -> list[Outcome]:
    """Run every job; outcomes in the order of ``jobs``.

    ``workers``: processes of the local pool (1: in this process) or of the local Dask
    cluster started when ``scheduler`` is None; ``on_done`` is called with each outcome
    as it completes; ``connect_timeout_s`` bounds the wait for a Dask scheduler;
    ``frames``: the camera frames of each job's recording, for a progress bar in frames
    (it moves as frames are replayed in process, by whole jobs from workers).
    """
    if engine not in ENGINES:
        msg = f"unknown engine {engine!r}: choose one of {', '.join(ENGINES)}"
        raise ReplayError(msg)
    if workers < 1:
        msg = f"--jobs must be at least 1, got {workers}"
        raise ReplayError(msg)
    if scheduler and engine != "dask":
        msg = "--scheduler needs --engine dask"
        raise ReplayError(msg)
    sizes = list(frames) if frames is not None and len(frames) == len(jobs) else [1] * len(jobs)
    bar = Progress(sum(sizes), "replay (frames)" if frames is not None else "replay", progress)
    out: list[Outcome | None] = [None] * len(jobs)
    moved = [0] * len(jobs)

    def step(i: int) -> Callable[[int], None]:
        def advance(n: int) -> None:
            n = min(n, sizes[i] - moved[i])
            moved[i] += n
            bar.advance(n)

        return advance

    def done(i: int, res: Outcome) -> None:
        out[i] = res
        bar.advance(sizes[i] - moved[i], _label(jobs[i]))
        moved[i] = sizes[i]
        if on_done is not None:
            on_done(res)

    try:
        if engine == "dask":
            _dask(jobs, workers, scheduler, done, connect_timeout_s)
        elif workers == 1 or len(jobs) <= 1:
            for i, job in enumerate(jobs):
                done(i, run_safely(job, step(i) if frames is not None else None, READ_AHEAD))
        else:
            _pool(jobs, workers, done)
    finally:
        bar.close()
    return [r for r in out if r is not None]


def _pool(jobs: Sequence[Job], workers: int, done: Callable[[int, Outcome], None]) -> None:
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor, as_completed
    from concurrent.futures.process import BrokenProcessPool

    ctx = multiprocessing.get_context("spawn")
    pool = ProcessPoolExecutor(max_workers=min(workers, len(jobs)), mp_context=ctx)
    try:
        futures = {pool.submit(run_safely, job): i for i, job in enumerate(jobs)}
        for fut in as_completed(futures):
            i = futures[fut]
            try:
                done(i, fut.result())
            except BrokenProcessPool:
                done(i, JobFailure(jobs[i], "the worker process died (out of memory?)"))
    except BaseException:
        # Ctrl-C: cancel what has not started and stop our own workers, not wait for them
        procs = list(getattr(pool, "_processes", {}).values())
        pool.shutdown(wait=False, cancel_futures=True)
        for proc in procs:
            proc.terminate()
        raise
    pool.shutdown(wait=True)


def dask_client(scheduler: str | None, workers: int, timeout_s: float) -> tuple[Any, Any]:
    """(client, cluster): a client of ``scheduler``, or of a new ``LocalCluster`` of
    ``workers`` processes (then ``cluster`` is it, for the caller to close); any failure
    to get one is a one-line ReplayError."""
    try:
        from distributed import Client, LocalCluster
    except ImportError:
        msg = "--engine dask needs dask.distributed: pip install 'rovlock[cluster]'"
        raise ReplayError(msg) from None
    cluster = None
    try:
        if scheduler:
            _probe(scheduler, timeout_s)
            client = Client(scheduler, timeout=f"{timeout_s}s")
        else:
            cluster = LocalCluster(
                n_workers=workers,
                threads_per_worker=1,
                processes=True,
                host="127.0.0.1",
                dashboard_address=None,
            )
            client = Client(cluster)
    except Exception as exc:  # noqa: BLE001 - any way of not getting a client: one line
        if cluster is not None:
            cluster.close()
        # OSError / ValueError say it themselves; anything else (a worker's address answers
        # the handshake, then fails the client's calls with TypeError) needs its type
        detail = (
            str(exc)
            if isinstance(exc, OSError | ValueError)
            else (f"{type(exc).__name__}: {exc} (is it a Dask scheduler?)")
        )
        msg = f"cannot reach the Dask scheduler {scheduler or '(local)'}: {detail}"
        raise ReplayError(msg.strip().splitlines()[0]) from None
    return client, cluster


def _dask(
    jobs: Sequence[Job],
    workers: int,
    scheduler: str | None,
    done: Callable[[int, Outcome], None],
    timeout_s: float,
) -> None:
    client, cluster = dask_client(scheduler, workers, timeout_s)
    from distributed import as_completed  # importable: dask_client got a client

    try:
        # worker processes have their own working directory: a path relative to ours
        # would name another file there (or none), so they get it absolute
        shipped = [replace(job, path=os.path.abspath(job.path)) for job in jobs]
        futures = client.map(run_on_dask_worker, shipped, pure=False)
        index = {f.key: i for i, f in enumerate(futures)}
        for fut in as_completed(futures):
            i = index[fut.key]
            try:
                res = fut.result()
            except Exception as exc:  # noqa: BLE001 - a worker lost or a task error: one line
                text = f"{type(exc).__name__}: {exc}".strip().splitlines()[0]
                res = JobFailure(jobs[i], f"dask task failed: {text}")
            if isinstance(res, JobFailure):
                res = JobFailure(jobs[i], res.message)  # the caller's job, as given
            done(i, res)
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def _probe(address: str, timeout_s: float) -> None:
    """Connect to ``address`` and complete Dask's handshake within ``timeout_s``, or raise.

    ``Client(timeout=)`` bounds the TCP connect only: a port that accepts and then says
    nothing (another service, a stuck process) makes it wait for the handshake forever
    (measured: still waiting after 60 s).  The probe runs on its own event loop in its
    own thread, so it also works where the caller already runs a loop (Jupyter).
    """
    import asyncio
    import threading

    from distributed.comm import connect

    async def handshake() -> None:
        # a second more than connect's own retries, so that a refused port says so
        comm = await asyncio.wait_for(connect(address, timeout=timeout_s), timeout_s + 1.0)
        await comm.close()

    errors: list[BaseException] = []

    def target() -> None:
        try:
            asyncio.run(handshake())
        except BaseException as exc:  # noqa: BLE001 - handed to the caller's thread
            errors.append(exc)

    thread = threading.Thread(target=target, name="dask-probe", daemon=True)
    thread.start()
    thread.join(timeout_s + 3.0)  # asyncio.wait_for has ended it by then
    if thread.is_alive() or (errors and isinstance(errors[0], TimeoutError)):
        msg = f"no answer from it as a Dask server within {timeout_s + 1.0:g} s"
        raise TimeoutError(msg)
    if errors:
        exc = errors[0]
        if isinstance(exc, OSError | ValueError):
            raise exc
        msg = f"not a Dask server? {type(exc).__name__}: {exc}"
        raise OSError(msg) from None
