"""The jitter buffer and the depacketiser, packet by packet (no sockets, an explicit clock)."""

from __future__ import annotations

import pytest

from lockctl.errors import LockctlError
from lockctl.video.jitter import JitterBuffer, JitterConfig, Out, RtpPacket, parse_rtp
from lockctl.video.rtp_source import H264Depacketizer

MS = 1_000_000


def pkt(
    seq: int,
    *,
    ts: int = 0,
    ssrc: int = 1,
    marker: bool = False,
    payload: bytes = b"\x41x",
    t_ms: float = 0.0,
) -> RtpPacket:
    return RtpPacket(seq & 0xFFFF, ts, ssrc, 96, marker, payload, int(t_ms * MS), 0)


def seqs(out: list[Out]) -> list[int | str]:
    return [o.packet.seq if o.packet else f"{o.kind}{o.lost or ''}" for o in out]


def started(first: int, config: JitterConfig | None = None) -> JitterBuffer:
    """A buffer whose stream is confirmed (three packets in a row, RFC 3550's probation)
    by the three numbers before ``first``, all released: ``first`` passes at once."""
    jb = JitterBuffer(config)
    got = [o for s in range(first - 3, first) for o in jb.push(pkt(s))]
    assert seqs(got) == [s & 0xFFFF for s in range(first - 3, first)]
    assert jb.held == jb.on_probation == 0 and jb.stats.stray == 0
    return jb


def test_the_first_stream_is_taken_once_three_packets_in_a_row_confirm_it() -> None:
    jb = JitterBuffer()
    assert jb.push(pkt(500, ssrc=9)) == []  # junk before the stream: adopts nothing
    assert jb.push(pkt(10)) == [] and jb.push(pkt(11)) == []
    assert seqs(jb.push(pkt(12))) == [10, 11, 12] and seqs(jb.push(pkt(13))) == [13]
    assert jb.stats.stray == 1 and jb.stats.restarts == 0


def test_in_order_packets_pass_at_once_across_the_16_bit_wrap() -> None:
    jb = JitterBuffer()
    got: list[int | str] = []
    for k, s in enumerate(range(65530, 65542)):
        got += seqs(jb.push(pkt(s, t_ms=k)))
    assert got == [s & 0xFFFF for s in range(65530, 65542)]
    assert jb.stats.lost == jb.stats.reordered == 0 and jb.held == 0


def test_a_reordered_packet_inside_the_window_is_put_back_in_place() -> None:
    jb = started(65535, JitterConfig(latency_ms=50))
    out = jb.push(pkt(65535)) + jb.push(pkt(1, t_ms=1)) + jb.push(pkt(2, t_ms=2))
    assert seqs(out) == [65535] and jb.deadline_ns() == 51 * MS
    assert jb.poll(40 * MS) == []
    assert seqs(jb.push(pkt(0, t_ms=45))) == [0, 1, 2]
    assert jb.stats.reordered == 1 and jb.stats.lost == 0


def test_a_gap_is_declared_lost_after_the_window_and_a_late_packet_dropped() -> None:
    jb = started(10, JitterConfig(latency_ms=50))
    jb.push(pkt(10))
    jb.push(pkt(13, t_ms=5))
    assert jb.poll(54 * MS) == []
    assert seqs(jb.poll(55 * MS)) == ["lost2", 13]
    assert jb.push(pkt(11, t_ms=60)) == [] and jb.stats.late == 1
    assert jb.push(pkt(11, t_ms=61)) == [] and jb.stats.duplicate == 1  # a copy of a late one
    assert jb.push(pkt(13, t_ms=62)) == [] and jb.stats.duplicate == 2
    assert jb.stats.lost == 2 and jb.stats.received == 8


def test_the_window_in_packets_bounds_what_is_held() -> None:
    jb = started(0, JitterConfig(latency_ms=1000, max_packets=4))
    jb.push(pkt(0))
    out: list[Out] = []
    for s in range(2, 7):
        out += jb.push(pkt(s))
    assert seqs(out) == ["lost1", 2, 3, 4, 5, 6] and jb.held == 0


def test_duplicates_inside_the_buffer_are_ignored() -> None:
    jb = started(0)
    jb.push(pkt(0))
    jb.push(pkt(2))
    jb.push(pkt(2))
    assert seqs(jb.push(pkt(1))) == [1, 2] and jb.stats.duplicate == 1


def test_a_new_ssrc_confirmed_by_three_packets_flushes_and_restarts() -> None:
    jb = started(100)
    jb.push(pkt(100))
    jb.push(pkt(102))
    assert jb.push(pkt(7, ssrc=2)) == [] and jb.push(pkt(8, ssrc=2)) == []
    out = jb.push(pkt(9, ssrc=2))
    assert seqs(out) == ["lost1", 102, "restart", 7, 8, 9] and jb.stats.restarts == 1


def test_one_stray_packet_of_another_ssrc_restarts_nothing() -> None:
    jb = started(100)
    assert seqs(jb.push(pkt(100))) == [100]
    assert jb.push(pkt(5, ssrc=99)) == []  # junk that parses as RTP: on probation
    assert seqs(jb.push(pkt(101))) == [101]
    assert jb.push(pkt(6, ssrc=98)) == [] and jb.push(pkt(7, ssrc=97)) == []  # no run
    assert seqs(jb.push(pkt(102))) == [102]
    assert jb.stats.restarts == 0 and jb.stats.stray == 3 and jb.stats.late == 0


def test_a_sequence_jump_restarts_only_when_the_next_packets_confirm_it() -> None:
    jb = started(100)
    jb.push(pkt(100))
    assert jb.push(pkt(30000)) == []  # one stray packet: on probation
    assert seqs(jb.push(pkt(101))) == [101] and jb.stats.stray == 1 and jb.stats.restarts == 0
    assert jb.push(pkt(40000)) == [] and jb.push(pkt(40001)) == []
    assert seqs(jb.push(pkt(40002))) == ["restart", 40000, 40001, 40002]
    assert jb.stats.restarts == 1


def test_a_restart_with_the_same_ssrc_and_lower_numbers_is_told_by_its_timestamps() -> None:
    jb = JitterBuffer()
    for s in range(50, 60):
        jb.push(pkt(s, ts=3000 * s))
    assert jb.push(pkt(55, ts=3000 * 55)) == [] and jb.stats.duplicate == 1  # a true copy
    out = [o for s in range(20, 23) for o in jb.push(pkt(s, ts=3000 * 70))]
    assert seqs(out) == ["restart", 20, 21, 22] and jb.stats.restarts == 1


def test_parse_rtp_skips_csrcs_extension_and_padding() -> None:
    ext = b"\xbe\xde\x00\x01" + b"\x00" * 4
    raw = bytes([0x80 | 0x20 | 0x10 | 0x01, 0x80 | 96]) + (5).to_bytes(2, "big")
    raw += (9).to_bytes(4, "big") + (3).to_bytes(4, "big") + b"\x00" * 4 + ext
    raw += b"\x65abc" + b"\x00\x00\x02"  # payload, then 2 bytes of padding counted by the last
    p = parse_rtp(raw, 1, 2)
    assert p is not None and (p.seq, p.ts, p.ssrc, p.pt, p.marker) == (5, 9, 3, 96, True)
    assert p.payload == b"\x65abc\x00"
    assert parse_rtp(b"\x40" + raw[1:], 1, 2) is None and parse_rtp(raw[:8], 1, 2) is None


def test_bad_windows_are_refused() -> None:
    with pytest.raises(LockctlError, match="latency"):
        JitterConfig(latency_ms=-1)
    with pytest.raises(LockctlError, match="window"):
        JitterConfig(max_packets=0)
    with pytest.raises(LockctlError, match="damage policy"):
        H264Depacketizer(policy="repair")


def fu(kind: int, body: bytes, *, start: bool = False, end: bool = False) -> bytes:
    return bytes([0x60 | 28, (0x80 if start else 0) | (0x40 if end else 0) | kind]) + body


def feed(dp: H264Depacketizer, items: list[Out]) -> list:
    units = []
    for it in items:
        units += dp.feed(it)
    return units


def packet(seq: int, ts: int, payload: bytes, marker: bool = False) -> Out:
    return Out("packet", pkt(seq, ts=ts, payload=payload, marker=marker))


def test_a_unit_with_a_lost_fragment_is_cut_there_and_flagged_then_its_gop_too() -> None:
    sps, pps = b"\x67\x42\x00\x1f", b"\x68\xce"
    dp = H264Depacketizer()
    units = feed(
        dp,
        [
            packet(0, 0, sps),
            packet(1, 0, pps),
            packet(2, 0, fu(5, b"AA", start=True)),
            Out("lost", lost=1),
            packet(4, 0, fu(5, b"CC", end=True), marker=True),
            packet(5, 3000, b"\x41PP", marker=True),
            packet(6, 6000, sps),
            packet(7, 6000, pps),
            packet(8, 6000, b"\x65II", marker=True),
            packet(9, 9000, b"\x41QQ", marker=True),
        ],
    )
    assert [u.damage for u in units] == ["loss", "reference", "", ""]
    assert units[0].data.endswith(b"\x00\x00\x00\x01\x65AA")  # cut, never spliced
    assert units[0].lost_packets == 1 and units[0].keyframe
    assert dp.stats.damaged_units == 1 and dp.stats.units == 4


def test_the_drop_policy_waits_for_the_next_clean_idr() -> None:
    dp = H264Depacketizer(policy="drop")
    units = feed(
        dp,
        [
            packet(0, 0, b"\x65I0", marker=True),
            packet(1, 3000, b"\x41P1", marker=True),
            Out("lost", lost=2),
            packet(4, 9000, fu(1, b"P3", end=True), marker=True),  # its head is gone
            packet(5, 12000, b"\x41P4", marker=True),
            packet(6, 15000, b"\x65I5", marker=True),
        ],
    )
    assert [u.data[-2:] for u in units] == [b"I0", b"P1", b"I5"]
    assert dp.stats.dropped_units == 2


def test_units_before_the_first_keyframe_and_after_a_restart_are_dropped() -> None:
    dp = H264Depacketizer(sprop=b"\x00\x00\x00\x01\x67S\x00\x00\x00\x01\x68P")
    units = feed(
        dp,
        [
            packet(0, 0, b"\x41P0", marker=True),
            packet(1, 3000, b"\x65I1", marker=True),
            Out("restart"),
            packet(9, 100, b"\x41P2", marker=True),
            packet(10, 200, b"\x65I3", marker=True),
        ],
    )
    assert [u.data[-2:] for u in units] == [b"I1", b"I3"] and dp.stats.dropped_units == 2
    assert units[0].data.startswith(b"\x00\x00\x00\x01\x67S")  # SPS/PPS put in front


def test_a_lost_marker_packet_ends_the_unit_at_the_next_timestamp() -> None:
    dp = H264Depacketizer()
    units = feed(
        dp,
        [
            packet(0, 0, b"\x65I0", marker=True),
            packet(1, 3000, b"\x41A"),
            Out("lost", lost=1),
            packet(3, 6000, b"\x41B", marker=True),
        ],
    )
    assert [(u.data[-1:], u.damage) for u in units] == [
        (b"0", ""),
        (b"A", "loss"),
        (b"B", "reference"),
    ]
