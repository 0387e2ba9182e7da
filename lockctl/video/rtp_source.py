"""H.264 over RTP (RFC 6184) received on a UDP port: jitter buffer, depacketiser, decode.

The path of a packet: ``socket -> lockctl.video.jitter.JitterBuffer`` (order, duplicates, late
packets, gaps declared lost after the window, sender restarts) ``-> H264Depacketizer``
(single NAL, STAP-A, FU-A into one Annex-B access unit per RTP timestamp) ``->
H264Decoder``.  What the decoder is given is what is recorded, so replay is bit-exact,
damaged frames included.

An access unit touched by a loss is *damaged*.  Policy ``conceal`` (the default) passes it
to the decoder with what arrived: every NAL unit that came whole, and a fragmented NAL
unit cut at its first missing fragment (never spliced across a hole); FFmpeg's decoder
conceals the missing macroblocks from the previous picture.  The frames after it up to
the next clean keyframe decode from a damaged reference: they are flagged ``reference``.
Policy ``drop`` gives the decoder nothing from a damaged unit until the next whole IDR
(a clean picture or none; with a long GOP that is many frames).  Either way, units before
the first keyframe (at start, after a sender restart) are dropped: nothing could decode
them.  Every frame's damage (``VideoFrame.damage``, ``lost_packets``) is recorded by the
engine as a ``video_damage`` event, so a dataset user sees which frames were damaged.
"""

from __future__ import annotations

import socket
import struct
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, NamedTuple

from lockctl.errors import LockctlError
from lockctl.video.frames import H264Decoder, VideoFrame
from lockctl.video.jitter import JitterBuffer, JitterConfig, Out, RtpPacket, parse_rtp

START_CODE = b"\x00\x00\x00\x01"
POLICIES = ("conceal", "drop")
_VCL = frozenset(range(1, 6))


class Unit(NamedTuple):
    """One access unit as handed to the decoder."""

    data: bytes  # Annex B
    rtp_ts: int
    wall_ns: int  # wall clock when its first packet arrived
    keyframe: bool
    lost_packets: int  # packets lost in the gaps next to this unit's packets
    damage: str  # "" | "loss" (this unit lost data) | "reference" (an earlier one did)


@dataclass
class UnitStats:
    units: int = 0  # access units handed to the decoder
    damaged_units: int = 0  # of those, with lost data
    dropped_units: int = 0  # not handed on (damaged under "drop", before a keyframe, empty)


class H264Depacketizer:
    """Ordered packets and gaps (``lockctl.video.jitter.Out``) in, access units out."""

    def __init__(self, *, sprop: bytes = b"", policy: str = "conceal") -> None:
        if policy not in POLICIES:
            msg = f"unknown damage policy {policy!r}: one of {', '.join(POLICIES)}"
            raise LockctlError(msg)
        self.policy = policy
        self.stats = UnitStats()
        self.sps_pps = sprop  # Annex-B SPS+PPS from the SDP, or the last seen in-band
        self._nals: list[bytes] = []
        self._fu: bytearray | None = None
        self._fu_broken = False  # a fragment of the NAL being assembled is missing
        self._ts: int | None = None  # the open unit's timestamp
        self._wall = 0
        self._lost = 0
        self._damaged = False
        self._carry = 0  # packets lost since the last packet (a unit's tail or the next's)
        self._carry_open = False  # ... while a unit was open: the tail is that unit's
        self._before = False  # whole units before this one were lost: its references are
        self._need_key = True  # resync: nothing goes to the decoder before a keyframe
        self._tainted = False  # an earlier unit of this GOP was damaged

    def feed(self, item: Out) -> list[Unit]:
        """One item; the units it completed (none, one, or two when a unit's marker
        packet was lost and the next unit fits in the packet that showed it)."""
        if item.kind == "lost":
            if self._ts is not None:  # the open unit lost its tail
                self._lost += item.lost
                self._damaged = True
                self._fu_broken = self._fu is not None
                self._carry_open = True
            self._carry += item.lost
            return []
        if item.kind == "restart":
            units = self._close()
            self._need_key, self._tainted, self._carry = True, False, 0
            return units
        assert item.packet is not None
        return self._packet(item.packet)

    def _packet(self, pkt: RtpPacket) -> list[Unit]:
        units: list[Unit] = []
        if self._ts is not None and pkt.ts != self._ts:
            units = self._close()  # its marker packet was lost (or the sender sets none)
        if self._ts is None:
            self._ts, self._wall = pkt.ts, pkt.wall_ns
            if self._carry:
                p = pkt.payload
                starts = bool(p) and ((p[0] & 0x1F) != 28 or (len(p) > 1 and p[1] & 0x80 != 0))
                if not starts:  # its head is gone
                    self._lost, self._damaged = self._carry, True
                elif not self._carry_open:  # whole units before it are gone
                    self._lost, self._before = self._carry, True
        self._carry, self._carry_open = 0, False
        self._depacketise(pkt.payload)
        if pkt.marker:
            units += self._close()
        return units

    def _depacketise(self, p: bytes) -> None:
        if not p:
            return
        kind = p[0] & 0x1F
        if 1 <= kind <= 23:
            self._end_fu()
            self._nals.append(p)
        elif kind == 24:  # STAP-A: 16-bit sizes
            self._end_fu()
            i = 1
            while i + 2 <= len(p):
                (n,) = struct.unpack_from("!H", p, i)
                if i + 2 + n > len(p):
                    break
                self._nals.append(p[i + 2 : i + 2 + n])
                i += 2 + n
        elif kind == 28 and len(p) > 2:  # FU-A
            start, stop = p[1] & 0x80, p[1] & 0x40
            if start:
                self._end_fu()
                self._fu = bytearray([(p[0] & 0xE0) | (p[1] & 0x1F)])
                self._fu_broken = False
            if self._fu is not None and not self._fu_broken:
                self._fu += p[2:]
            if stop:
                self._end_fu()

    def _end_fu(self) -> None:
        """The NAL being assembled is done: whole, or cut at its first missing fragment."""
        if self._fu is not None and len(self._fu) > 1:
            self._nals.append(bytes(self._fu))
        self._fu, self._fu_broken = None, False

    def _close(self) -> list[Unit]:
        self._end_fu()
        nals, ts, lost = self._nals, self._ts, self._lost
        types = {n[0] & 0x1F for n in nals if n}
        key = 5 in types
        # a keyframe needs no earlier unit: whole units lost before it do not damage it
        damaged = self._damaged or (self._before and not key)
        lost = lost if damaged else 0
        self._nals, self._ts, self._lost, self._damaged, self._before = [], None, 0, False, False
        if ts is None:
            return []
        if 7 in types and 8 in types and not damaged:
            self.sps_pps = b"".join(START_CODE + n for n in nals if n and n[0] & 0x1F in (7, 8))
        drop = self.policy == "drop"
        if damaged and (drop or not types & _VCL):
            self.stats.dropped_units += 1  # "drop", or nothing of its picture arrived
            self._need_key = self._need_key or drop
            self._tainted = True
            return []
        if not types & _VCL or (self._need_key and not key):
            self.stats.dropped_units += 1  # no picture in it, or no keyframe to decode it from
            return []
        self._need_key = False
        if key and not damaged:
            self._tainted = False
        damage = "loss" if damaged else ("reference" if self._tainted else "")
        self._tainted = self._tainted or damaged
        data = b"".join(START_CODE + n for n in nals if n)
        if key and 7 not in types and self.sps_pps:
            data = self.sps_pps + data  # a recording may start at any keyframe
        self.stats.units += 1
        self.stats.damaged_units += damaged
        return [Unit(data, ts, self._wall, key, lost, damage)]


def counters(jitter: JitterBuffer, depay: H264Depacketizer) -> dict[str, int]:
    """The receive counters as shown in the snapshot, the summary and the metadata."""
    j, u = jitter.stats, depay.stats
    return {
        "received": j.received,
        "lost": j.lost,
        "reordered": j.reordered,
        "late": j.late,
        "duplicate": j.duplicate,
        "restarts": j.restarts,
        "stray": j.stray,
        "units": u.units,
        "damaged_units": u.damaged_units,
        "dropped_units": u.dropped_units,
    }


class RtpH264Source:
    """H.264 over RTP on a UDP port (BlueOS: port 5600, payload 96)."""

    def __init__(
        self,
        port: int,
        *,
        host: str = "0.0.0.0",
        payload_type: int | None = None,
        sprop: bytes = b"",
        jitter: JitterConfig | None = None,
        policy: str = "conceal",
        clock: Callable[[], int] = time.time_ns,
        monotonic: Callable[[], int] = time.monotonic_ns,
    ) -> None:
        self.describe = f"rtp://{host}:{port}"
        self._addr, self._pt = (host, port), payload_type
        self._clock, self._mono = clock, monotonic
        self._sock: socket.socket | None = None
        self.jitter = JitterBuffer(jitter)
        self.depay = H264Depacketizer(sprop=sprop, policy=policy)
        self._decoder = H264Decoder()
        self._seq = 0
        self._ready: list[Unit] = []
        self.ended = False

    @property
    def lost_packets(self) -> int:
        return self.jitter.stats.lost

    def counters(self) -> dict[str, int]:
        return counters(self.jitter, self.depay)

    def metadata(self) -> dict[str, Any]:
        """What the session metadata records about the receive path (``video``)."""
        return {
            "jitter": self.jitter.config.to_dict(),
            "damage_policy": self.depay.policy,
            "counters": self.counters(),
        }

    def open(self) -> None:
        sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4 << 20)  # a 1080p IDR is ~200 KB
        try:
            sock.bind(self._addr)
        except OSError as exc:
            sock.close()
            msg = f"cannot listen for video on {self.describe}: {exc.strerror or exc}"
            raise LockctlError(msg) from None
        self._sock = sock

    def close(self) -> None:
        if self._sock is not None:
            self._sock.close()
            self._sock = None

    def read(self, timeout_s: float) -> VideoFrame | None:
        """The next access unit decoded (a ``VideoFrame``), or None within the timeout."""
        assert self._sock is not None, "open() first"
        deadline = self._mono() + int(timeout_s * 1e9)
        while not self._ready:
            now = self._mono()
            self._take(self.jitter.poll(now))
            if self._ready:
                break
            gap = self.jitter.deadline_ns()
            wait = min(deadline, gap if gap is not None else deadline) - now
            if now >= deadline:
                return None
            self._sock.settimeout(max(wait, 0) / 1e9)
            try:
                data = self._sock.recv(65536)
            except (TimeoutError, OSError):
                continue
            pkt = parse_rtp(data, self._mono(), self._clock())
            if pkt is None or (self._pt is not None and pkt.pt != self._pt):
                continue
            self._take(self.jitter.push(pkt))
        return self._frame(self._ready.pop(0))

    def _take(self, items: list[Out]) -> None:
        for item in items:
            self._ready += self.depay.feed(item)

    def _frame(self, unit: Unit) -> VideoFrame:
        img = self._decoder.decode(unit.data)
        self._seq += 1
        h, w = img.shape[:2] if img is not None else (0, 0)
        return VideoFrame(
            self._seq,
            unit.wall_ns,
            "h264",
            unit.data,
            img,
            w,
            h,
            unit.keyframe,
            self._mono(),
            unit.rtp_ts,
            unit.lost_packets,
            unit.damage,
        )
