"""Helpers of the tests that run the ``rovlock`` CLI against a vehicle: the command as a
subprocess, a free loopback port, and ``rovlock sim`` as the vehicle.

Shared by tests/engine (test_cli_vehicle, test_preflight, test_preflight_kill) and
tests/tui (test_tui_faults).
"""

from __future__ import annotations

import socket
import subprocess
import sys
from collections.abc import Iterator
from contextlib import contextmanager

from tests.support.cli import ENV, rovlock  # noqa: F401 - the vehicle tests import them here


def free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@contextmanager
def sim_vehicle(*extra: str) -> Iterator[str]:
    """``rovlock sim --no-video`` sending MAVLink to a free loopback port, with ``extra``
    options (e.g. ``--signing-key FILE``); yields the ``udpin:`` URL a ground station
    listens on, and ends the simulator afterwards."""
    port = free_udp_port()
    sim = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "lockctl",
            "sim",
            "--no-video",
            "--mavlink",
            f"udpout:127.0.0.1:{port}",
            "--status-every",
            "0",  # nothing printed: nobody reads the pipe until the end
            *extra,
        ],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
        env=ENV,
    )
    try:
        yield f"udpin:127.0.0.1:{port}"
    finally:
        sim.terminate()
        sim.communicate(timeout=20)
