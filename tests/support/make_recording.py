"""Test recordings: a small "live" lock session recorded as the engine records it.

A generated scene (a textured target drifting smoothly over a textured background,
seeded) is JPEG-encoded once, decoded, and fed to the real ``lockctl.core.lock_core.LockCore``
(real tracker, failure detector, PI); every frame, attitude, truth box and every record
the core returns (tracks, deviations, commands, lock_start with ROI, parameters and
seeds, track_lost, lock_stop) goes through ``recorder.writer.SessionWriter`` (small chunks,
so that a truncated copy still holds whole chunks).  Like the
live engine under load, the core skips some frames (every ``skip_every``-th), so the
file says which frames the tracker processed.

``scenario="fail"`` makes the target jump away (a cut) at frame ``n // 2``: a tracker
that the failure detector catches there leaves a ``track_lost`` in the file.
``fmt="h264"`` records H.264 (libx264, one Annex-B access unit per frame) instead.

Run as a script to make one: ``python tests/replay/make_recording.py OUT_DIR TRACKER``.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from lockctl.geometry import Box
from recorder import records as R
from tests.support.metadata import session_metadata_for

WIDTH, HEIGHT = 320, 240
FPS = 30.0
FRAME_NS = int(1e9 / FPS)
T0 = 1_700_000_000_000_000_000
ROI = Box(120.0, 90.0, 64.0, 52.0)


def _texture(rng: np.random.Generator, h: int, w: int, cell: int) -> np.ndarray:
    small = rng.integers(0, 256, (h // cell + 1, w // cell + 1, 3), dtype=np.uint8)
    big = cv2.resize(small, (w + cell, h + cell), interpolation=cv2.INTER_LINEAR)
    return big[:h, :w]


def roi_for(width: int) -> Box:
    """The operator's box at a frame width (the target scales with the frame)."""
    k = width / WIDTH
    return Box(
        float(round(ROI.x * k)),
        float(round(ROI.y * k)),
        float(round(ROI.w * k)),
        float(round(ROI.h * k)),
    )


class Scene:
    """Deterministic frames and the target's true box for each frame."""

    def __init__(
        self, seed: int, n: int, scenario: str = "drift", width: int = WIDTH, height: int = HEIGHT
    ) -> None:
        rng = np.random.default_rng(seed)
        self.k = width / WIDTH
        self.roi = roi_for(width)
        self.background = (_texture(rng, height, width, 24) // 3 + 40).astype(np.uint8)
        w, h = int(self.roi.w), int(self.roi.h)
        self.target = _texture(rng, h, w, 6)
        cv2.rectangle(self.target, (0, 0), (w - 1, h - 1), (255, 255, 255), 2)
        self.n = n
        self.scenario = scenario

    def box(self, i: int) -> Box:
        t = i / FPS
        x = self.roi.x + 14.0 * self.k * math.sin(2 * math.pi * 0.35 * t)
        y = self.roi.y + 8.0 * self.k * math.sin(2 * math.pi * 0.22 * t + 0.5)
        if self.scenario == "fail" and i >= self.n // 2:  # the cut: far away, bottom left
            x, y = (12.0 + 0.4 * (i - self.n // 2)) * self.k, 150.0 * self.k
        return Box(float(round(x)), float(round(y)), self.roi.w, self.roi.h)

    def render(self, i: int) -> np.ndarray:
        img = self.background.copy()
        b = self.box(i)
        x, y = int(b.x), int(b.y)
        img[y : y + int(b.h), x : x + int(b.w)] = self.target
        return img


class _H264:
    def __init__(self, width: int, height: int) -> None:
        import av

        self.ctx = av.CodecContext.create("libx264", "w")
        self.ctx.width, self.ctx.height, self.ctx.pix_fmt = width, height, "yuv420p"
        self.ctx.time_base = __import__("fractions").Fraction(1, int(FPS))
        self.ctx.options = {"tune": "zerolatency", "preset": "ultrafast", "bframes": "0"}
        self.av = av

    def encode(self, img: np.ndarray, i: int) -> bytes:
        frame = self.av.VideoFrame.from_ndarray(img, format="bgr24")
        frame.pts = i
        return b"".join(bytes(p) for p in self.ctx.encode(frame))


def metadata(
    name: str, tracker: Any, core: Any, fmt: str, width: int = WIDTH, height: int = HEIGHT
) -> dict[str, Any]:
    """The recording's metadata, built by lockctl.metadata (tests.support.metadata): the
    ``tracker`` made for the lock describes itself (params, seeds) before the lock."""
    return session_metadata_for(
        name,
        core=core,
        tracker=tracker,
        fmt=fmt,
        width=width,
        height=height,
        fps=FPS,
        source="tests/support/make_recording.py",
    )


def make_recording(
    out_dir: Path,
    tracker: str,
    *,
    n: int = 40,
    seed: int = 3,
    scenario: str = "drift",
    disturbance: str = "no",
    skip_every: int = 4,
    fmt: str = "jpeg",
    truth: bool = True,
    tracker_seed: int = 7,
    name: str | None = None,
    chunk_bytes: int = 128 * 1024,
    width: int = WIDTH,
    height: int = HEIGHT,
    lock_on_truth: bool = False,
) -> Path:
    """Record one session; returns the finished ``.mcap``.  ``lock_on_truth``: the
    operator's box is the target's true box of the lock frame (not ``scene.roi``), as a
    tracking sequence's first ground-truth line is (tests/export/test_sequences*.py)."""
    from lockctl.core.control import DEFAULT_GAINS
    from lockctl.core.lock_core import CoreFrame, LockCore
    from lockctl.trackers.factory import create_tracker
    from lockctl.video.frames import H264Decoder, decode_jpeg, encode_jpeg
    from recorder.writer import SessionWriter

    scene = Scene(seed, n, scenario, width, height)
    name = name or f"{disturbance}-disturb-s-{tracker}.mcap"
    truth_fn = (lambda: box_now[0]) if tracker == "truth" else None
    box_now: list[Box | None] = [None]
    core = LockCore(tracker=tracker, gains=DEFAULT_GAINS, seed=tracker_seed, truth=truth_fn)
    probe = (
        create_tracker(tracker, seed=tracker_seed, truth=truth_fn)
        if tracker == "truth"
        else create_tracker(tracker, seed=tracker_seed)
    )
    now = [T0]
    writer = SessionWriter(
        out_dir / name,
        metadata=metadata(name, probe, core, fmt, width, height),
        config_text="# make_recording\n",
        clock=lambda: now[0],
        chunk_bytes=chunk_bytes,
    )
    enc = _H264(width, height) if fmt == "h264" else None
    dec = H264Decoder() if fmt == "h264" else None
    with writer:
        for i in range(n):
            stamp = T0 + i * FRAME_NS
            now[0] = stamp + 1_000
            img = scene.render(i)
            if enc is not None and dec is not None:
                data = enc.encode(img, i)
                bgr = dec.decode(data)
            else:
                data = encode_jpeg(img)
                bgr = decode_jpeg(data)
            writer.submit(R.FrameRecord(i, stamp, fmt, data, width, height))
            yaw = 0.3 + 0.05 * math.sin(i / 7.0)
            att = R.ImuRecord(stamp - 2_000_000, 0.0, 0.0, yaw, 0.0, 0.0, 0.0, i * 33)
            writer.submit(att)
            tb = scene.box(i)
            box_now[0] = tb
            if truth:
                writer.submit(
                    R.TruthRecord(stamp, i, 0.0, 0.0, 1.0, 0.0, 0.0, yaw, True, tuple(tb), "")
                )
            frame = CoreFrame(i, stamp, bgr)
            if i == 1:
                out = core.lock(frame, tb if lock_on_truth else scene.roi, att, now[0])
            elif i > 1 and (skip_every <= 0 or i % skip_every != 3):
                out = core.step(frame, att, now[0])
            else:
                continue
            for rec in out.records:
                writer.submit(rec)
        now[0] += FRAME_NS
        for rec in core.unlock(now[0], frame_seq=n - 1).records:
            writer.submit(rec)
    return out_dir / name


if __name__ == "__main__":
    print(make_recording(Path(sys.argv[1]), sys.argv[2]))


def make_sim_recording(
    out_dir: Path,
    tracker: str,
    *,
    n: int = 45,
    disturbance: str = "with",
    seed: int = 2,
    skip_every: int = 4,
    tracker_seed: int = 5,
    lock_on_truth: bool = False,
) -> Path:
    """A closed-loop session on the simulator (``lockctl.sim.lockstep.Lockstep``, virtual
    time, 320x240): the real LockCore commands the simulated ArduSub, as live.  The lock
    is on the true box rounded to pixels, or (``lock_on_truth``) on the true box itself."""
    from lockctl.core.control import DEFAULT_GAINS
    from lockctl.core.lock_core import CoreFrame, LockCore
    from lockctl.sim.config import SimConfig
    from lockctl.sim.lockstep import Lockstep
    from lockctl.trackers.factory import create_tracker
    from lockctl.video.frames import decode_jpeg, encode_jpeg
    from recorder.writer import SessionWriter

    cfg = SimConfig(object="s", disturbance=disturbance, seed=seed, width=WIDTH, height=HEIGHT)
    sim = Lockstep(cfg)
    sim.arm()
    sim.set_mode("MANUAL")
    name = f"{disturbance}-disturb-s-{tracker}.mcap"
    core = LockCore(tracker=tracker, gains=DEFAULT_GAINS, seed=tracker_seed)
    probe = create_tracker(tracker, seed=tracker_seed)
    now = [T0]
    meta = session_metadata_for(
        name,
        core=core,
        tracker=probe,
        width=WIDTH,
        height=HEIGHT,
        fps=FPS,
        source="tests/support/make_recording.py (lockstep)",
        simulator=cfg,
    )
    writer = SessionWriter(
        out_dir / name,
        metadata=meta,
        config_text="# sim\n",
        clock=lambda: now[0],
        chunk_bytes=128 * 1024,
    )
    frame_ns = round(1e9 / cfg.fps)
    with writer:
        for i in range(n):
            stamp = T0 + sim.time_ns
            now[0] = stamp + 1_000
            data = encode_jpeg(sim.render())
            frame = CoreFrame(i, stamp, decode_jpeg(data))
            att = sim.attitude()._replace(stamp_ns=stamp - 1_000_000)
            truth = sim.truth()
            writer.submit(R.FrameRecord(i, stamp, "jpeg", data, WIDTH, HEIGHT))
            writer.submit(att)
            writer.submit(truth.record(i)._replace(stamp_ns=stamp))
            out = None
            if i == 1:
                assert truth.box is not None, "the target must be in view at lock start"
                tb = truth.box
                box = Box(
                    float(round(tb.x)), float(round(tb.y)), float(round(tb.w)), float(round(tb.h))
                )
                out = core.lock(frame, tb if lock_on_truth else box, att, now[0])
            elif i > 1 and (skip_every <= 0 or i % skip_every != 3):
                out = core.step(frame, att, now[0])
            if out is not None:
                for rec in out.records:
                    writer.submit(rec)
                sim.manual_control(*out.command)
            else:
                sim.manual_control(*core.command)
            sim.advance(frame_ns)
        now[0] += frame_ns
        for rec in core.unlock(now[0], frame_seq=n - 1).records:
            writer.submit(rec)
    return out_dir / name


def make_jpeg_session(
    path: Path,
    *,
    n: int = 12,
    lock_at: int | None = 1,
    drop: set[int] | None = None,
    stop_at: int | None = None,
    stop_seq: bool = True,
    camera_offset_ns: int = 0,
) -> Path:
    """Frames only (no live tracker), with a lock_start at ``lock_at`` (None: none) and
    the frames in ``drop`` left out of the file: the odd cases a real log can have.

    ``stop_at``: a lock_stop when frame ``stop_at`` is the newest, at its seq (as the
    engine records it now) or, ``stop_seq=False``, at -1 (as older recordings have it).
    Events are stamped by the wall clock; ``camera_offset_ns`` puts the frames' own
    stamps on another clock (a camera's), as a real camera's are."""
    from lockctl.core.control import DEFAULT_GAINS
    from lockctl.core.lock_core import LockCore, event
    from lockctl.trackers.factory import create_tracker
    from lockctl.video.frames import encode_jpeg
    from recorder.writer import SessionWriter

    scene = Scene(1, n)
    name = path.name.rsplit("-", 1)[1].split(".")[0]
    core = LockCore(tracker=name, gains=DEFAULT_GAINS)
    meta = metadata(path.name, create_tracker(name), core, "jpeg")
    with SessionWriter(path, metadata=meta, clock=lambda: T0) as w:
        for i in range(n):
            if i not in (drop or set()):
                w.submit(
                    R.FrameRecord(
                        i,
                        T0 + camera_offset_ns + i * FRAME_NS,
                        "jpeg",
                        encode_jpeg(scene.render(i)),
                        WIDTH,
                        HEIGHT,
                    )
                )
            if i == lock_at:
                detail = {
                    "roi": list(scene.roi),
                    "tracker": name,
                    "params": {},
                    "seeds": {"cv2_rng": 0},
                    "ref_yaw": 0.0,
                }
                w.submit(event(T0 + i * FRAME_NS, "lock_start", i, **detail))
            if i == stop_at:
                w.submit(
                    event(
                        T0 + i * FRAME_NS + 1_000,
                        "lock_stop",
                        i if stop_seq else -1,
                        reason="operator",
                        was="locked",
                    )
                )
    return path
