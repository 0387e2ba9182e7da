"""The simulator's child process (``python -m lockctl.engine.simchild FD``).

It runs :class:`lockctl.sim.vehicle.SimVehicle` and answers the engine's
:class:`lockctl.engine.simbridge.SimProcess` over the socket pair ``FD``: start, the
truth calls, stop.  Kept apart from ``simbridge`` so that running it with ``-m`` does
not import it twice (the package imports ``simbridge``).
"""

from __future__ import annotations

import sys
from typing import Any


def _child(conn: Any) -> None:
    import signal

    # the engine decides when the simulator ends (after its neutral and its recording)
    for sig in (signal.SIGINT, signal.SIGHUP, signal.SIGTERM):
        signal.signal(sig, signal.SIG_IGN)
    try:
        config, mavlink, video, key = conn.recv()
        from lockctl.sim.vehicle import SimVehicle

        sim = SimVehicle(config, mavlink=mavlink, video=video, signing_key=key)
        sim.start()
    except BaseException as exc:  # noqa: BLE001 - reported to the parent as one line
        conn.send((False, f"{type(exc).__name__}: {exc}" if not str(exc) else str(exc)))
        return
    conn.send((True, "ready"))
    try:
        while True:
            try:
                name, args = conn.recv()
            except (EOFError, OSError):
                break  # the engine is gone
            if name == "stop":
                break
            try:
                target: Any = sim
                for part in name.split("."):  # e.g. "mavlink.stop": a test cuts the link
                    target = getattr(target, part)
                conn.send((True, target(*args)))
            except Exception as exc:  # noqa: BLE001
                conn.send((False, str(exc)))
    finally:
        sim.stop()
        try:
            conn.send((True, None))
        except OSError:
            pass


if __name__ == "__main__":
    from multiprocessing.connection import Connection

    _child(Connection(int(sys.argv[1])))
