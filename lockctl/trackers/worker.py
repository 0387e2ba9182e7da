"""The worker process of a hosted tracker: ``python -m lockctl.trackers.worker FD``.

It serves one plugin tracker to :class:`lockctl.trackers.isolation.IsolatedTracker` over
the socket ``FD``: ``start`` (sys.path, spec, params, seed: the factory and ``seed(n)``
in the in-process host ``lockctl.trackers.protocol.Tracker``, which checks the frames
and the results), ``init`` and ``update``.  Every answer is ``(kind, value)``: ``ok``,
``error`` (a LockctlError's one line) or ``fault`` (any other exception, ``SystemExit``
and ``KeyboardInterrupt`` included, in one line).  SIGINT is ignored (a terminal's
Ctrl-C reaches the whole process group: rovlock itself ends the worker); the worker
dies with its parent (``PR_SET_PDEATHSIG``) and ends at the socket's end.
"""

from __future__ import annotations

import ctypes
import os
import pickle
import signal
import sys
from multiprocessing.connection import Connection
from typing import Any

PR_SET_PDEATHSIG = 1


def _die_with_parent() -> None:
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)
    except (OSError, AttributeError):
        pass  # not Linux: the worker ends at its next read of the closed socket


def _one_line(exc: BaseException) -> str:
    text = " ".join(str(exc).split())
    return f"{type(exc).__name__}: {text}" if text else type(exc).__name__


class _Server:
    def __init__(self) -> None:
        self.tracker: Any = None

    def handle(self, what: str, payload: Any) -> tuple[str, Any]:
        from lockctl.errors import LockctlError
        from lockctl.geometry import Box
        from lockctl.trackers.protocol import UnrecordableError

        try:
            if what == "start":
                path, spec, params, seed = payload
                sys.path[:] = list(path)  # where rovlock found the plugin
                from lockctl.trackers.factory import create_tracker

                self.tracker = t = create_tracker(spec, params=params, seed=seed)
                info = {"params": t.params, "seeds": t.seeds, "fixed_scale": t.fixed_scale}
                pickle.dumps(info)  # what cannot be sent is refused here, in one line
                return "ok", info
            if what == "init":
                frame, box = payload
                self.tracker.init(frame, Box(*box))
                return "ok", tuple(self.tracker.last_box)
            if what == "update":
                ok, box = self.tracker.update(payload)
                t = self.tracker
                return "ok", (bool(ok), tuple(float(v) for v in box), t.failure, t.error)
            return "fault", f"unknown request {what!r}"
        except UnrecordableError as exc:
            return "unrecordable", str(exc)
        except LockctlError as exc:
            return "error", str(exc)
        except BaseException as exc:  # noqa: BLE001 - SystemExit, KeyboardInterrupt too
            return "fault", _one_line(exc)


def main(argv: list[str]) -> int:
    _die_with_parent()
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    conn = Connection(int(argv[0]))
    server = _Server()
    while True:
        try:
            what, payload = pickle.loads(conn.recv_bytes())
        except (EOFError, OSError):
            return 0
        answer = server.handle(what, payload)
        try:
            data = pickle.dumps(answer, protocol=5)
        except BaseException as exc:  # noqa: BLE001 - a value that cannot be pickled
            data = pickle.dumps(("fault", _one_line(exc)), protocol=5)
        try:
            conn.send_bytes(data)
        except OSError:
            return 0


if __name__ == "__main__":
    try:
        code = main(sys.argv[1:])
    except BaseException:  # noqa: BLE001 - the worker never prints a traceback
        code = 3
    sys.stdout.flush()
    os._exit(code)
