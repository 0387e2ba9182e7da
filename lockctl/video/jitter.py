"""An RTP jitter buffer: packets in as they arrive, out in sequence order with the gaps named.

What a receiver on a tether or Wi-Fi link needs (RFC 3550, as GStreamer's rtpjitterbuffer
and ffmpeg's RTP demuxer do it), kept free of sockets and clocks so it can be tested
packet by packet:

- packets are ordered by their 16-bit sequence number, unwrapped to an extended (64-bit)
  number relative to the highest seen, so the wrap from 65535 to 0 is no event;
- a packet in order is released at once (a clean link adds no delay); behind a gap the
  buffer holds what came later for at most ``latency_ms`` after the first of them
  arrived, or until ``max_packets`` are held, then declares the gap lost and goes on;
- a packet for a number already released is *late* (it had been declared lost) or a
  *duplicate* (it had been released); either is dropped;
- a packet that arrived after one with a higher number but in time is *reordered*;
- a sender restart, a new SSRC, or with the same SSRC a jump of more than
  ``max_dropout`` forward or ``max_misorder`` back, or numbers we already passed
  carrying newer timestamps, that three packets confirm (RFC 3550's probation: the same
  SSRC, numbers close together, no packet of the current stream between them; the first
  stream is taken the same way, so junk before it adopts nothing),
  flushes what is held and starts over at the new numbers; the consumer is told
  (``Out.kind == "restart"``) so it can resync.  What was on probation and not confirmed
  (a stray datagram, another sender, junk that parses as RTP) is counted ``stray`` and
  dropped: it restarts nothing and the stream goes on as if it had not come.

Every packet pushed is accounted for: ``received == released + duplicate + late + stray
+ held + on_probation`` at any moment (the property tests check it).
"""

from __future__ import annotations

import struct
from collections import deque
from dataclasses import asdict, dataclass
from typing import Any, NamedTuple

from lockctl.errors import LockctlError

_RECENT = 4096  # numbers remembered as lost, to tell late packets from duplicates
_PROBATION = 3  # consecutive packets that confirm a sender restart (RFC 3550: 2 after 1)
_PROBATION_SSRCS = 8  # SSRCs on probation at once (junk of many more: the oldest go)


class RtpPacket(NamedTuple):
    seq: int  # 16-bit sequence number
    ts: int  # 32-bit RTP timestamp
    ssrc: int
    pt: int
    marker: bool
    payload: bytes
    arrival_ns: int  # monotonic ns (the buffer's deadlines)
    wall_ns: int  # wall clock ns (the frame stamp)


def parse_rtp(pkt: bytes, arrival_ns: int, wall_ns: int) -> RtpPacket | None:
    """RFC 3550 header (CSRCs, extension and padding skipped); None if not RTP v2."""
    if len(pkt) < 12 or pkt[0] >> 6 != 2:
        return None
    seq, ts, ssrc = struct.unpack_from("!HII", pkt, 2)
    off = 12 + 4 * (pkt[0] & 0x0F)
    if pkt[0] & 0x10:  # header extension
        if off + 4 > len(pkt):
            return None
        off += 4 + 4 * struct.unpack_from("!H", pkt, off + 2)[0]
    end = len(pkt) - (pkt[-1] if pkt[0] & 0x20 else 0)
    if off > end:
        return None
    return RtpPacket(
        seq, ts, ssrc, pkt[1] & 0x7F, bool(pkt[1] >> 7), pkt[off:end], arrival_ns, wall_ns
    )


@dataclass(frozen=True)
class JitterConfig:
    latency_ms: float = 50.0  # the longest a gap is waited for
    max_packets: int = 512  # held behind a gap at most (a 1080p IDR is 150-300 packets)
    max_dropout: int = 3000  # RFC 3550 appendix A.1
    max_misorder: int = 100

    def __post_init__(self) -> None:
        if not 0 <= self.latency_ms <= 2000:
            msg = f"jitter latency {self.latency_ms} ms must be within 0..2000"
            raise LockctlError(msg)
        if not 1 <= self.max_packets <= 65536:
            msg = f"jitter window {self.max_packets} packets must be within 1..65536"
            raise LockctlError(msg)

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


@dataclass
class JitterStats:
    received: int = 0  # valid RTP packets of the stream, duplicates and late ones included
    lost: int = 0  # declared lost (a late arrival does not take that back)
    reordered: int = 0  # arrived after a higher number, still in time
    late: int = 0  # arrived after it had been declared lost
    duplicate: int = 0
    restarts: int = 0  # new SSRC or a confirmed sequence jump
    stray: int = 0  # on probation and never confirmed (another sender, junk), dropped


class Out(NamedTuple):
    """One item in sequence order: a packet, a gap of ``lost`` packets, a restart."""

    kind: str  # "packet" | "lost" | "restart"
    packet: RtpPacket | None = None
    lost: int = 0


class JitterBuffer:
    def __init__(self, config: JitterConfig | None = None) -> None:
        self.config = config or JitterConfig()
        self.stats = JitterStats()
        self._latency_ns = int(self.config.latency_ms * 1e6)
        self._ssrc: int | None = None
        self._next = 0  # extended number of the next packet to release
        self._high = 0  # highest extended number seen
        self._buf: dict[int, RtpPacket] = {}
        self._lost_set: set[int] = set()
        self._lost_order: deque[int] = deque()
        # per SSRC, the packets that may be a restart (or the first stream), not yet three
        self._probation: dict[int, list[RtpPacket]] = {}
        self._high_ts = 0  # RTP timestamp of the highest-numbered packet

    def push(self, pkt: RtpPacket) -> list[Out]:
        """Take one packet; return what can be released now, in order."""
        self.stats.received += 1
        if self._ssrc is None or pkt.ssrc != self._ssrc:
            # the first stream, another sender, or junk: only three packets in a row
            # make it the stream (a stray datagram before the stream adopts nothing)
            return self._on_probation(pkt)
        ext = self._extend(pkt.seq)
        delta = ext - self._next
        if self._suspicious(ext, delta, pkt):
            return self._on_probation(pkt)
        self.stats.stray += self.on_probation  # what was on probation were strays
        self._probation = {}
        if delta < 0:
            self._classify_old(ext)
            return []
        if ext in self._buf:
            self.stats.duplicate += 1
            return []
        self._store(ext, pkt)
        return self._drain(pkt.arrival_ns)

    @property
    def on_probation(self) -> int:
        """Packets held as a possible sender restart, not yet confirmed."""
        return sum(len(held) for held in self._probation.values())

    def poll(self, now_ns: int) -> list[Out]:
        """Release what a gap's deadline allows by ``now_ns`` (call when nothing arrives)."""
        return self._drain(now_ns)

    def deadline_ns(self) -> int | None:
        """When the gap at the head will be declared lost; None when no packet waits."""
        if not self._buf:
            return None
        return min(p.arrival_ns for p in self._buf.values()) + self._latency_ns

    @property
    def held(self) -> int:
        return len(self._buf)

    # -- internals ----------------------------------------------------------------------
    def _extend(self, seq: int) -> int:
        """The extended number closest to the highest seen (wrap-around of 16 bits)."""
        d = ((seq - self._high + 0x8000) & 0xFFFF) - 0x8000
        return self._high + d

    def _suspicious(self, ext: int, delta: int, pkt: RtpPacket) -> bool:
        """A jump too far, or an old number with a timestamp newer than the newest packet's
        (a sender restarted with the same SSRC and numbers below ours; assumes no B-frames,
        as BlueOS and every zerolatency encoder send)."""
        cfg = self.config
        if delta > cfg.max_dropout or delta < -cfg.max_misorder:
            return True
        return ext <= self._high and 0 < (pkt.ts - self._high_ts) & 0xFFFFFFFF < 1 << 31

    def _on_probation(self, pkt: RtpPacket) -> list[Out]:
        """Hold it; MIN_SEQUENTIAL + 1 (3) packets of one SSRC with numbers close together
        (within ``max_misorder`` of the first held: a lossy or reordering link still
        confirms its stream, random junk never does) are a restart, or before any stream,
        the stream.  A copy of a held packet is a duplicate."""
        if pkt.ssrc not in self._probation and len(self._probation) >= _PROBATION_SSRCS:
            oldest = next(iter(self._probation))  # junk of many SSRCs: the oldest goes
            self.stats.stray += len(self._probation.pop(oldest))
        prob = self._probation.setdefault(pkt.ssrc, [])
        if prob:
            d = ((pkt.seq - prob[0].seq + 0x8000) & 0xFFFF) - 0x8000
            if any(p.seq == pkt.seq for p in prob):
                self.stats.duplicate += 1
                return []
            if abs(d) > self.config.max_misorder:
                self.stats.stray += len(prob)  # strays after all
                prob.clear()
        prob.append(pkt)
        if len(prob) < _PROBATION:
            return []
        del self._probation[pkt.ssrc]
        self.stats.stray += self.on_probation  # the other candidates were strays
        self._probation = {}
        held = list(prob)
        if self._ssrc is None:  # the first stream: no restart to tell
            out: list[Out] = []
            self._reset(held[0])
        else:
            out = self._restart(held[0])
        exts = sorted((self._extend(p.seq), i) for i, p in enumerate(held))
        self._next = exts[0][0]  # from the lowest held number on
        for ext, i in exts:
            self._store(ext, held[i])
        return out + self._drain(pkt.arrival_ns)

    def _store(self, ext: int, pkt: RtpPacket) -> None:
        if ext < self._high:
            self.stats.reordered += 1
        else:
            self._high, self._high_ts = ext, pkt.ts
        self._buf[ext] = pkt

    def _classify_old(self, ext: int) -> None:
        if ext in self._lost_set:
            self._lost_set.discard(ext)  # a second copy of it is a duplicate
            self.stats.late += 1
        else:
            self.stats.duplicate += 1

    def _reset(self, pkt: RtpPacket) -> None:
        self._ssrc = pkt.ssrc
        self._high = self._next = (1 << 32) + pkt.seq  # room below for misordered packets
        self._high_ts = pkt.ts
        self._buf.clear()
        self._lost_set.clear()
        self._lost_order.clear()
        self._probation = {}

    def _restart(self, pkt: RtpPacket) -> list[Out]:
        """Everything held goes out (its gaps lost), then the stream starts over at pkt."""
        out = self._drain(None)
        self.stats.restarts += 1
        self._reset(pkt)
        return [*out, Out("restart")]

    def _drain(self, now_ns: int | None) -> list[Out]:
        """Release in order; ``now_ns`` None flushes every gap at once."""
        out: list[Out] = []
        buf = self._buf
        while buf:
            pkt = buf.pop(self._next, None)
            if pkt is not None:
                out.append(Out("packet", pkt))
                self._next += 1
                continue
            deadline = self.deadline_ns()
            expired = now_ns is None or (deadline is not None and now_ns >= deadline)
            if not expired and len(buf) <= self.config.max_packets:
                break
            first = min(buf)
            self._declare_lost(self._next, first)
            out.append(Out("lost", lost=first - self._next))
            self._next = first
        return out

    def _declare_lost(self, start: int, stop: int) -> None:
        self.stats.lost += stop - start
        for ext in range(max(start, stop - _RECENT), stop):
            self._lost_set.add(ext)
            self._lost_order.append(ext)
        while len(self._lost_order) > _RECENT:
            self._lost_set.discard(self._lost_order.popleft())
