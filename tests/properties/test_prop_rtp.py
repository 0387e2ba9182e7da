"""Properties of the RTP receive path: ``parse_rtp``, the jitter buffer and the H.264
depacketiser, on packets in any order, with loss, duplication, junk of other SSRCs,
sender restarts and the 16-bit sequence wrap.  Never an exception; frames out in order;
the counters add up."""

from __future__ import annotations

import struct

from hypothesis import given
from hypothesis import strategies as st

from lockctl.video.jitter import JitterBuffer, JitterConfig, Out, RtpPacket, parse_rtp
from lockctl.video.rtp_source import START_CODE, H264Depacketizer

MS = 1_000_000


@given(st.binary(max_size=200), st.integers(0, 2**63), st.integers(0, 2**63))
def test_parse_rtp_never_raises_and_keeps_the_payload_inside(data: bytes, a: int, w: int) -> None:
    pkt = parse_rtp(data, a, w)
    if pkt is not None:
        assert len(data) >= 12 and data[0] >> 6 == 2
        assert len(pkt.payload) <= len(data) - 12 and pkt.payload in data
        assert 0 <= pkt.seq < 65536 and 0 <= pkt.pt < 128


@st.composite
def arrivals(draw: st.DrawFn) -> tuple[list[RtpPacket], int]:
    """A stream (payload = its index), perturbed as a bad link would: reordered within a
    few places, some lost, some duplicated, junk of random SSRCs between; maybe a sender
    restart (a new SSRC and numbers) part way."""
    n = draw(st.integers(1, 120))
    seq0 = draw(st.integers(0, 65535))
    ssrc = draw(st.integers(1, 2**32 - 1))
    restart_at = draw(st.one_of(st.none(), st.integers(0, n - 1)))
    seq1 = draw(st.integers(0, 65535))
    pkts = []
    for i in range(n):
        s, src = (seq0 + i, ssrc) if restart_at is None or i < restart_at else (seq1 + i, ssrc ^ 1)
        pkts.append(RtpPacket(s & 0xFFFF, 3000 * i, src, 96, False, struct.pack("!I", i), 0, 0))
    order = list(range(n))
    for _ in range(draw(st.integers(0, n))):  # local swaps: reordering
        i = draw(st.integers(0, n - 1))
        j = min(n - 1, i + draw(st.integers(1, 5)))
        if restart_at is None or (i < restart_at) == (j < restart_at):
            order[i], order[j] = order[j], order[i]
    out: list[RtpPacket] = []
    junk = 0
    for k in order:
        r = draw(st.integers(0, 19))
        if r == 0:
            continue  # lost
        out.append(pkts[k])
        if r == 1:
            out.append(pkts[k])  # duplicated
        if r == 2:
            junk += 1
            jssrc = draw(st.integers(1, 2**32 - 1).filter(lambda x: x not in (ssrc, ssrc ^ 1)))
            out.append(RtpPacket(draw(st.integers(0, 65535)), 0, jssrc, 96, False, b"junk", 0, 0))
    t = 0
    timed = []
    for p in out:
        t += draw(st.integers(0, 30)) * MS // 10
        timed.append(p._replace(arrival_ns=t))
    return timed, junk


@given(arrivals(), st.integers(0, 100), st.integers(1, 600))
def test_the_jitter_buffer_releases_in_order_once_and_accounts_for_every_packet(
    case: tuple[list[RtpPacket], int], latency: int, window: int
) -> None:
    packets, _junk = case
    jb = JitterBuffer(JitterConfig(latency_ms=latency, max_packets=window))
    out: list[Out] = []
    for p in packets:
        out += jb.push(p)
        c = jb.stats
        held = jb.held + jb.on_probation
        released = sum(o.kind == "packet" for o in out)
        assert c.received == released + c.duplicate + c.late + c.stray + held
    out += jb.poll(10**15)
    seen: dict[int, int] = {}  # per SSRC: the last index released
    for o in out:
        if o.kind == "restart":
            seen.clear()
        elif o.kind == "packet":
            assert o.packet is not None and o.packet.payload != b"junk"
            (idx,) = struct.unpack("!I", o.packet.payload)
            last = seen.get(o.packet.ssrc, -1)
            assert idx > last, (idx, last)  # in order, never twice
            seen[o.packet.ssrc] = idx
        else:
            assert o.kind == "lost" and o.lost > 0
    s = jb.stats
    assert min(s.lost, s.late, s.duplicate, s.stray, s.reordered, s.restarts) >= 0
    assert s.restarts <= 1  # the sender's restart at most: junk never restarts anything


@st.composite
def nal_payloads(draw: st.DrawFn) -> bytes:
    kind = draw(st.sampled_from([1, 5, 7, 8, 24, 28, 0, 31]))
    body = draw(st.binary(max_size=40))
    if kind == 28:
        fu = draw(st.integers(0, 255))
        return bytes([0x60 | 28, fu]) + body
    return bytes([0x60 | kind]) + body


items = st.one_of(
    st.tuples(st.just("packet"), st.integers(0, 5), nal_payloads(), st.booleans()),
    st.tuples(st.just("lost"), st.integers(1, 10), st.just(b""), st.just(False)),
    st.tuples(st.just("restart"), st.just(0), st.just(b""), st.just(False)),
)


@given(st.lists(items, max_size=80), st.sampled_from(["conceal", "drop"]))
def test_the_depacketiser_never_raises_and_its_units_are_annex_b(
    feed: list[tuple[str, int, bytes, bool]], policy: str
) -> None:
    dp = H264Depacketizer(policy=policy)
    units = []
    seq = 0
    for kind, n, payload, marker in feed:
        if kind == "packet":
            seq += 1
            pkt = RtpPacket(seq & 0xFFFF, 3000 * n, 1, 96, marker, payload, 0, 0)
            units += dp.feed(Out("packet", pkt))
        elif kind == "lost":
            units += dp.feed(Out("lost", lost=n))
        else:
            units += dp.feed(Out("restart"))
    assert dp.stats.units == len(units)
    assert dp.stats.damaged_units == sum(u.damage == "loss" for u in units)
    for u in units:
        assert u.data.startswith(START_CODE) and u.damage in ("", "loss", "reference")
        assert (u.lost_packets > 0) <= (u.damage == "loss")
