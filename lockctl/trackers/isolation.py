"""A plugin tracker runs in a worker process of its own, every call under a deadline.

A third-party tracker is code rovlock does not control: it may raise ``SystemExit`` or
``KeyboardInterrupt``, block for ever, call ``os._exit`` or print on stdout.  Inside the
engine's control thread (or replay's, or the bench's) any of those took the vehicle's
control loop or the whole command with it (docs/core.md, "Plugin trackers").  So every
tracker that is not one of rovlock's own (the seven OpenCV built-ins and the simulator's
``truth`` run in process, at no cost) is *hosted*: :func:`host_tracker` gives an
:class:`IsolatedTracker`, which starts ``python -m lockctl.trackers.worker`` and talks
to it over a socket pair (pickled frames and answers; the worker's stdout and stderr
both go to rovlock's stderr, so a plugin's ``print`` never lands in ``--json`` output).

- Every ``update`` has a deadline (``deadline_s``, default :data:`DEADLINE_S`): past it
  the worker is killed (SIGKILL) and the frame fails with ``failure = "timeout"``.  The
  start (spawn, import, factory, ``init``) has :data:`START_DEADLINE_S`.
- Any exception in the worker, ``BaseException`` included, is that frame's failure
  ``exception`` with its one-line message (``init``: a one-line LockctlError); a worker
  that dies (``os._exit``, a crash, killed) is ``exception`` with how it ended.
- ``cancel`` (a ``threading.Event``, the engine's close) ends a wait at once: the worker
  is killed and the call fails as a timeout, so a signal is honoured within a poll slice.

The worker is killed when its :class:`IsolatedTracker` is garbage (``weakref.finalize``)
and dies with rovlock (Linux ``PR_SET_PDEATHSIG``; else at its next read of the socket).
"""

from __future__ import annotations

import pickle
import socket
import subprocess
import sys
import threading
import time
import weakref
from multiprocessing.connection import Connection
from typing import Any

import numpy as np

from lockctl.errors import LockctlError
from lockctl.geometry import Box
from lockctl.trackers.opencv import check_seed
from lockctl.trackers.protocol import EXCEPTION, TIMEOUT, UnrecordableError

#: an update past this many seconds fails as ``timeout`` (``--tracker-deadline``)
DEADLINE_S = 1.0
#: the worker's start: interpreter, imports, the plugin's factory and init
START_DEADLINE_S = 30.0
POLL_S = 0.05  # how often a wait looks at ``cancel``
IN_PROCESS = "in-process"
PROCESS = "process"


def check_deadline(value: Any) -> float:
    """A deadline is a finite number of seconds > 0 (LockctlError otherwise)."""
    try:
        d = float(value)
    except (TypeError, ValueError):
        d = float("nan")
    if not (d > 0 and d < 1e6):
        msg = f"tracker deadline {value!r} must be a number of seconds > 0"
        raise LockctlError(msg)
    return d


def isolated(spec: str) -> bool:
    """Whether ``spec`` is hosted in a worker process (every tracker but rovlock's own)."""
    from lockctl.trackers.registry import BUILTIN, resolve

    return spec != "truth" and resolve(spec).kind != BUILTIN


def host_tracker(
    name: str,
    *,
    params: dict[str, Any] | None = None,
    seed: int = 0,
    truth: Any = None,
    deadline_s: float = DEADLINE_S,
    cancel: threading.Event | None = None,
) -> Any:
    """The tracker ``name`` in its host: in process for the built-ins and ``truth``
    (``lockctl.trackers.opencv.create_tracker``), else an :class:`IsolatedTracker`."""
    from lockctl.trackers.factory import create_tracker

    if not isolated(name):
        return create_tracker(name, params=params, seed=seed, truth=truth)
    return IsolatedTracker(name, params=params, seed=seed, deadline_s=deadline_s, cancel=cancel)


class _Dead(Exception):
    """The worker is gone (the reason is the message)."""


class _Late(Exception):
    """No answer by the deadline, or cancelled."""


def _kill(proc: subprocess.Popen[bytes], conn: Connection) -> None:
    if proc.poll() is None:
        proc.kill()
    try:
        proc.wait(timeout=2.0)
    except subprocess.TimeoutExpired:
        pass
    try:
        conn.close()
    except OSError:
        pass


class IsolatedTracker:
    """The :class:`lockctl.trackers.protocol.Tracker` interface, served by a worker process:
    ``init``, ``update``, ``failure``, ``error``, ``params``, ``seeds``, ``name``, ``spec``,
    ``source``, ``factory``, ``fixed_scale``, ``last_box``, ``updates``."""

    isolation = PROCESS

    def __init__(
        self,
        spec: str,
        *,
        params: dict[str, Any] | None = None,
        seed: int = 0,
        deadline_s: float = DEADLINE_S,
        cancel: threading.Event | None = None,
    ) -> None:
        from lockctl.trackers.registry import resolve

        check_seed(seed, "tracker seed")  # the built-ins' rule: 0..MAX_SEED, whole
        src = resolve(spec)
        self.name, self.spec, self.source = src.name, src.spec, src
        self.deadline_s = check_deadline(deadline_s)
        self._cancel = cancel
        self._given = dict(params or {})
        self._seed = seed
        self._info: dict[str, Any] = {}
        self.factory = self.spec
        self._last: Box | None = None
        self.updates = 0
        self.failure = ""
        self.error = ""
        self._gone = ""  # why the worker is gone ("" while it serves)
        self._cancelled = ""  # who cancelled the call under way (cancel())
        mine, theirs = socket.socketpair()
        try:
            # stdout and stderr of the plugin: rovlock's stderr (never its --json stdout)
            self._proc = subprocess.Popen(
                [sys.executable, "-m", "lockctl.trackers.worker", str(theirs.fileno())],
                stdin=subprocess.DEVNULL,
                stdout=2,
                stderr=2,
                pass_fds=(theirs.fileno(),),
                close_fds=True,
            )
        except OSError as exc:
            mine.close()
            msg = f"tracker {self.name}: cannot start its worker process: {exc}"
            raise LockctlError(msg) from None
        finally:
            theirs.close()
        self._conn = Connection(mine.detach())
        self._finalizer = weakref.finalize(self, _kill, self._proc, self._conn)
        job = (list(sys.path), self.spec, self._given, seed)
        self._info = self._call("start", job, START_DEADLINE_S, "start")

    # -- the calls ------------------------------------------------------------------------
    def _call(self, what: str, payload: Any, deadline_s: float, label: str) -> Any:
        """Send, wait for the answer (or the deadline, or cancel); LockctlError for a fault
        of the start, ``_Late`` / ``_Dead`` for the others."""
        try:
            answer = self._exchange(what, payload, deadline_s)
        except (_Late, _Dead) as exc:
            if what != "update":
                msg = f"tracker {self.name}: {label}: {exc}"
                raise LockctlError(msg) from None
            raise
        kind, value = answer
        if kind == "unrecordable":  # its params or seeds cannot be recorded: bad input
            raise UnrecordableError(str(value))
        if kind == "error":  # the plugin's own LockctlError or exception, one line
            raise LockctlError(str(value))
        if kind == "fault":
            msg = f"tracker {self.name}: {label} raised {value}"
            raise LockctlError(msg)
        return value

    def _exchange(self, what: str, payload: Any, deadline_s: float) -> tuple[str, Any]:
        if self._gone:
            raise _Dead(self._gone)
        try:
            self._conn.send_bytes(pickle.dumps((what, payload), protocol=5))
        except OSError:
            raise _Dead(self._ended()) from None
        t0 = time.monotonic()
        end = t0 + deadline_s
        while True:
            left = end - time.monotonic()
            if self._cancel is not None and self._cancel.is_set():
                self.cancel("the session closing")
            if self._cancelled:
                took = time.monotonic() - t0
                raise _Late(f"cancelled by {self._cancelled} after {took:.2f} s")
            if left <= 0:
                self.close(f"killed at the {deadline_s:g} s deadline")
                raise _Late(f"did not return within the {deadline_s:g} s deadline (killed)")
            try:
                if self._conn.poll(min(POLL_S, left)):
                    got = pickle.loads(self._conn.recv_bytes())
                    return (str(got[0]), got[1])
            except (EOFError, OSError, pickle.UnpicklingError):
                if self._cancelled:
                    continue  # killed by cancel() from another thread: said above
                raise _Dead(self._ended()) from None

    def _ended(self) -> str:
        """How the worker ended (it is reaped, so the status is known)."""
        try:
            code = self._proc.wait(timeout=1.0)
        except subprocess.TimeoutExpired:
            code = None
        self.close()
        if code is None:
            how = "closed its socket"
        elif code < 0:
            how = f"was killed by signal {-code}"
        else:
            how = f"exited with status {code}"
        self._gone = f"its worker process {how}"
        return self._gone

    def cancel(self, why: str) -> None:
        """End the call under way now (from any thread): the worker is killed and the
        call fails as a timeout, "cancelled by ``why``"."""
        self._cancelled = self._cancelled or why
        self.close(f"cancelled by {why}")

    def close(self, why: str = "closed") -> None:
        """Kill the worker (idempotent)."""
        if not self._gone:
            self._gone = f"its worker process was {why}"
        self._finalizer()

    # -- the Tracker interface ----------------------------------------------------------
    def init(self, frame_bgr: np.ndarray, box: Box) -> None:
        frame = np.ascontiguousarray(frame_bgr)
        got = self._call("init", (frame, tuple(box)), START_DEADLINE_S, "init")
        self._last = Box(*got)
        self.updates = 0
        self.failure = self.error = ""

    def update(self, frame_bgr: np.ndarray) -> tuple[bool, Box]:
        if self._last is None:
            msg = f"tracker {self.name}: update() before init()"
            raise LockctlError(msg)
        self.failure = self.error = ""
        self.updates += 1
        try:
            got = self._call("update", np.ascontiguousarray(frame_bgr), self.deadline_s, "update")
        except _Late as exc:
            self.failure, self.error = TIMEOUT, f"update: {exc}"
            return False, self._last
        except _Dead as exc:
            self.failure, self.error = EXCEPTION, f"update: {exc}"
            return False, self._last
        except LockctlError as exc:  # the frame's check in the worker (size, dtype)
            self.failure, self.error = EXCEPTION, str(exc)
            return False, self._last
        ok, box, failure, error = got
        self.failure, self.error = str(failure), str(error)
        if ok:
            self._last = Box(*box)
            return True, self._last
        return False, self._last

    @property
    def params(self) -> dict[str, Any]:
        own = self._info.get("params")
        return dict(own) if isinstance(own, dict) else dict(self._given)

    @property
    def seeds(self) -> dict[str, int]:
        own = self._info.get("seeds")
        return {str(k): int(v) for k, v in own.items()} if isinstance(own, dict) else {}

    @property
    def fixed_scale(self) -> bool | None:
        value = self._info.get("fixed_scale")
        return bool(value) if value is not None else None

    @property
    def last_box(self) -> Box | None:
        return self._last

    @property
    def pid(self) -> int:
        return int(self._proc.pid)

    def alive(self) -> bool:
        return not self._gone and self._proc.poll() is None
