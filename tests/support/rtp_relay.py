"""A seeded loopback UDP relay that treats packets the way a bad tether or Wi-Fi link does.

``sender -> 127.0.0.1:relay.port -> (drop, reorder, duplicate, delay, cut) -> 127.0.0.1:dst``.
Each packet's fate is drawn from ``random.Random(seed)`` in arrival order, so a run is
repeatable packet for packet.  A reordered packet is held back 2-20 ms (the packets behind
it overtake it); a delayed one 30-80 ms (past a 50 ms jitter window: it arrives late); a
duplicate is sent twice, 0-5 ms apart.  ``cut(seconds)`` drops everything for a while.
Two threads, both stopped by ``close()``; nothing but 127.0.0.1 is ever addressed.
"""

from __future__ import annotations

import heapq
import random
import socket
import threading
import time
from dataclasses import dataclass, field


@dataclass
class RelayCounts:
    seen: int = 0
    dropped: int = 0
    reordered: int = 0
    delayed: int = 0
    duplicated: int = 0
    cut: int = 0
    sent: int = 0


@dataclass
class Relay:
    dst_port: int
    loss: float = 0.0
    reorder: float = 0.0
    duplicate: float = 0.0
    delay: float = 0.0
    seed: int = 0
    counts: RelayCounts = field(default_factory=RelayCounts)

    def __post_init__(self) -> None:
        self._rng = random.Random(self.seed)
        self._rx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self._rx.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4 << 20)
        self._rx.bind(("127.0.0.1", 0))
        self._rx.settimeout(0.05)
        self.port = self._rx.getsockname()[1]
        self._tx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self._tx.setsockopt(socket.SOL_SOCKET, socket.SO_SNDBUF, 4 << 20)
        self._heap: list[tuple[float, int, bytes]] = []
        self._n = 0
        self._cut_until = 0.0
        self._cv = threading.Condition()
        self._stop = threading.Event()
        self._threads = [threading.Thread(target=f, daemon=True) for f in (self._recv, self._send)]
        for t in self._threads:
            t.start()

    @property
    def url(self) -> str:
        return f"udp://127.0.0.1:{self.port}"

    def cut(self, seconds: float) -> None:
        """Drop every packet for ``seconds`` from now (a total outage)."""
        self._cut_until = time.monotonic() + seconds

    def _schedule(self, at: float, data: bytes) -> None:
        self._n += 1
        heapq.heappush(self._heap, (at, self._n, data))

    def _recv(self) -> None:
        c, rng = self.counts, self._rng
        while not self._stop.is_set():
            try:
                data = self._rx.recv(65536)
            except OSError:
                continue
            now = time.monotonic()
            c.seen += 1
            draw = rng.random()  # one draw per packet per decision: repeatable
            extra, dup = rng.random(), rng.random()
            if now < self._cut_until:
                c.cut += 1
                continue
            with self._cv:
                if draw < self.loss:
                    c.dropped += 1
                    continue
                at = now
                if draw < self.loss + self.reorder:
                    c.reordered += 1
                    at += 0.002 + 0.018 * extra
                elif draw < self.loss + self.reorder + self.delay:
                    c.delayed += 1
                    at += 0.030 + 0.050 * extra
                self._schedule(at, data)
                if dup < self.duplicate:
                    c.duplicated += 1
                    self._schedule(at + 0.005 * extra, data)
                self._cv.notify()

    def _send(self) -> None:
        dst = ("127.0.0.1", self.dst_port)
        while not self._stop.is_set():
            with self._cv:
                if not self._heap:
                    self._cv.wait(0.05)
                    continue
                at = self._heap[0][0]
                wait = at - time.monotonic()
                if wait > 0:
                    self._cv.wait(wait)
                    continue
                _, _, data = heapq.heappop(self._heap)
            try:
                self._tx.sendto(data, dst)
                self.counts.sent += 1
            except OSError:
                pass

    def close(self) -> None:
        self._stop.set()
        with self._cv:
            self._cv.notify_all()
        for t in self._threads:
            t.join(1.0)
        self._rx.close()
        self._tx.close()
