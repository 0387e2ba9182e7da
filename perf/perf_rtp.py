"""The RTP receive path under loss and reordering: share of frames decoded, decode time,
and the receive path's CPU per frame (parse, jitter buffer, depacketiser, decode).

Usage: python perf/perf_rtp.py [--frames 60] [--sizes 720p,1080p] [--rates 0,1,2,5]

Frames are encoded up front (libx264 ultrafast/zerolatency, an IDR a second, 3 Mbit/s at
720p and 6 at 1080p, as a BlueOS camera sends), packetised by ``lockctl.sim.rtp`` (1200
byte packets), then impaired in virtual time with a seeded model: each packet is dropped
with probability p and, with probability p, delayed 2-20 ms (so later ones overtake it).
The receiver (``lockctl.video.rtp_source``) is fed in arrival order with the virtual clock, so
the jitter window acts as it would live while the figures do not depend on the machine's
load; CPU is ``time.process_time``.  The 0 % row is the baseline the others' ratios are
against.  ``decoded`` = frames that gave a picture (what the tracker can process),
``damaged`` = of the frames sent, those flagged ``loss``.
"""

from __future__ import annotations

import argparse
import json
import random
import sys
import time
from fractions import Fraction
from pathlib import Path

import cv2
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from lockctl.sim.rtp import RtpPacketizer
from lockctl.video.frames import H264Decoder
from lockctl.video.jitter import JitterBuffer, Out, parse_rtp
from lockctl.video.rtp_source import H264Depacketizer

SIZES = {"720p": (1280, 720, 3000), "1080p": (1920, 1080, 6000)}
FPS = 30
PERIOD_NS = 1_000_000_000 // FPS
PACE_NS = 50_000  # packets of one frame leave 50 us apart


def encode(size: str, frames: int) -> list[bytes]:
    import av

    w, h, kbps = SIZES[size]
    ctx = av.CodecContext.create("libx264", "w")
    ctx.width, ctx.height, ctx.pix_fmt = w, h, "yuv420p"
    ctx.time_base, ctx.framerate = Fraction(1, FPS), Fraction(FPS)
    ctx.options = {
        "preset": "ultrafast",
        "tune": "zerolatency",
        "x264-params": f"keyint={FPS}:min-keyint={FPS}:scenecut=0:threads=1:"
        f"bitrate={kbps}:vbv-maxrate={kbps}:vbv-bufsize={kbps // 2}",
    }
    rng = np.random.default_rng(5)
    tile = rng.integers(40, 220, (h // 8 + 2, w // 8 + 6, 3), dtype=np.uint8)
    tex = tile.repeat(8, 0).repeat(8, 1) + rng.integers(
        0, 12, (h // 8 * 8 + 16, w // 8 * 8 + 48, 3), np.uint8
    )
    units: list[bytes] = []
    for i in range(frames):
        img = np.ascontiguousarray(tex[:h, (2 * i) % 32 : (2 * i) % 32 + w])
        frame = av.VideoFrame.from_ndarray(
            cv2.cvtColor(img, cv2.COLOR_BGR2YUV_I420), format="yuv420p"
        )
        frame.pts = i
        units += [bytes(p) for p in ctx.encode(frame)]
    units += [bytes(p) for p in ctx.encode(None)]
    return units


def impaired(units: list[bytes], rate: float, seed: int) -> tuple[list[tuple[int, bytes]], int]:
    """(arrival ns, packet) in arrival order, and the packets sent."""
    pz = RtpPacketizer(ssrc=7, seq0=65000, mtu=1200)  # wraps within the first seconds
    rng = random.Random(seed)
    sent, out = 0, []
    for i, unit in enumerate(units):
        for k, pkt in enumerate(pz.packetize(unit, i * PERIOD_NS)):
            sent += 1
            t = i * PERIOD_NS + k * PACE_NS
            r = rng.random()
            if r < rate:
                continue
            if r < 2 * rate:
                t += int(rng.uniform(2e6, 20e6))
            out.append((t, pkt))
    out.sort(key=lambda x: x[0])
    return out, sent


def receive(packets: list[tuple[int, bytes]], policy: str) -> dict[str, float]:
    jb, dp, dec = JitterBuffer(), H264Depacketizer(policy=policy), H264Decoder()
    decoded = damaged = units = 0
    decode_s = 0.0

    def take(items: list[Out]) -> None:
        nonlocal decoded, damaged, units, decode_s
        for item in items:
            for unit in dp.feed(item):
                t0 = time.process_time()
                img = dec.decode(unit.data)
                decode_s += time.process_time() - t0
                units += 1
                decoded += img is not None
                damaged += unit.damage == "loss"

    cpu0 = time.process_time()
    for t, raw in packets:
        take(jb.poll(t))  # the read loop wakes at a gap's deadline
        pkt = parse_rtp(raw, t, t)
        if pkt is not None:
            take(jb.push(pkt))
    take(jb.poll(1 << 62))
    cpu = time.process_time() - cpu0
    s = jb.stats
    return {
        "decoded": decoded,
        "damaged": damaged,
        "units": units,
        "decode_s": decode_s,
        "cpu_s": cpu,
        "lost": s.lost,
        "reordered": s.reordered,
        "late": s.late,
        "dropped_units": dp.stats.dropped_units,
    }


def run(
    frames: int = 60,
    sizes: tuple[str, ...] = ("720p", "1080p"),
    rates: tuple[float, ...] = (0.0, 0.01, 0.02, 0.05),
) -> dict:
    rows = []
    for size in sizes:
        units = encode(size, frames)
        base_cpu = None
        for rate in rates:
            packets, sent = impaired(units, rate, seed=1)
            r = receive(packets, "conceal")
            n = len(units)
            cpu_ms = 1e3 * r["cpu_s"] / n
            base_cpu = base_cpu or cpu_ms
            rows.append(
                {
                    "size": size,
                    "loss_reorder_pct": 100 * rate,
                    "policy": "conceal",
                    "frames": n,
                    "packets": sent,
                    "decoded_pct": round(100 * r["decoded"] / n, 1),
                    "damaged_pct": round(100 * r["damaged"] / n, 1),
                    "dropped_units": r["dropped_units"],
                    "lost": r["lost"],
                    "reordered": r["reordered"],
                    "late": r["late"],
                    "decode_ms_per_frame": round(1e3 * r["decode_s"] / max(1, r["units"]), 2),
                    "receive_cpu_ms_per_frame": round(cpu_ms, 2),
                    "cpu_ratio_vs_clean": round(cpu_ms / base_cpu, 2),
                    "core_share_at_30fps_pct": round(cpu_ms * FPS / 10, 1),
                }
            )
        if 0.02 in rates:  # the other policy at 2 %, for comparison
            packets, _ = impaired(units, 0.02, seed=1)
            r = receive(packets, "drop")
            rows.append(
                {
                    "size": size,
                    "loss_reorder_pct": 2.0,
                    "policy": "drop",
                    "frames": len(units),
                    "decoded_pct": round(100 * r["decoded"] / len(units), 1),
                    "dropped_units": r["dropped_units"],
                }
            )
    return {"rows": rows}


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--frames", type=int, default=60)
    p.add_argument("--sizes", default="720p,1080p")
    p.add_argument("--rates", default="0,1,2,5", help="loss = reordering, percent")
    a = p.parse_args(argv)
    res = run(
        a.frames, tuple(a.sizes.split(",")), tuple(float(x) / 100 for x in a.rates.split(","))
    )
    for row in res["rows"]:
        print(json.dumps(row))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
