"""Simulator speed: render and step times, and how much faster than real time lockstep runs.

Figures (640x480, OpenCV on one thread, CPU time of this process so that other load on
the machine counts less):
- ``render_ms``: median World.render() per object and disturbance;
- ``step_ms``: median World.step of one 30 fps frame period (6-7 physics steps);
- ``lockstep_frame_ms``: median of one closed-loop frame in lockstep (MANUAL_CONTROL,
  advance one frame period through ArduSub and the physics, render, truth);
- ``realtime_ratio``: frame period / lockstep frame time (the issue asks >= 3 at 30 fps),
  with the world's defaults: turbulence, IMU errors, sensor noise, gain drift and motion
  blur on.  ``s-no-turn`` turns at ~33 deg/s (r = 500 in ALT_HOLD), so that the motion
  blur (~3 px) is applied on every frame; ``s-no-turn-fx-off`` is the same run with the
  camera's exposure and gain effects off, the baseline of what they cost;
- ``baseline_jpeg_ms``: JPEG q90 encode of the same frame, what the engine does to every
  simulator frame anyway; ``render_vs_jpeg`` is the ratio, comparable across machines.

Run alone: ``.venv/bin/python perf/perf_sim.py``; or with the others: ``python perf/run.py``.
"""

from __future__ import annotations

import json
import statistics
import time

import cv2

from lockctl.sim.config import SimConfig
from lockctl.sim.lockstep import Lockstep
from lockctl.sim.physics import Thrust
from lockctl.sim.world import World

FRAMES = 90


def _cpu_ms(fn, n: int) -> float:
    times = []
    for _ in range(n):
        t0 = time.process_time()
        fn()
        times.append((time.process_time() - t0) * 1000.0)
    return statistics.median(times)


def _wall_ms(fn, n: int) -> float:
    t0 = time.perf_counter()
    for _ in range(n):
        fn()
    return (time.perf_counter() - t0) * 1000.0 / n


def run() -> dict:
    threads = cv2.getNumThreads()
    cv2.setNumThreads(1)
    try:
        return _run()
    finally:
        cv2.setNumThreads(threads)


def _run() -> dict:
    out: dict[str, object] = {"size": "640x480", "fps": 30.0, "opencv_threads": 1}
    render: dict[str, float] = {}
    for obj in ("s", "l"):
        for dist in ("no", "bubble", "with"):
            world = World(SimConfig(object=obj, disturbance=dist))
            world.step(6.0, Thrust())  # into the pushes / bubbles
            world.render()

            def frame(world: World = world) -> None:
                world.step(1 / 30, Thrust(0.02, 0.01, 0.0, 0.01))
                world.render()

            render[f"{obj}-{dist}"] = round(_cpu_ms(frame, FRAMES), 3)
    out["render_ms"] = render
    world = World(SimConfig())
    out["step_ms"] = round(_cpu_ms(lambda: world.step(1 / 30, Thrust(0.1, 0, 0, 0)), 300), 4)
    frame_img = world.render()
    jpeg_ms = round(
        _cpu_ms(lambda: cv2.imencode(".jpg", frame_img, [cv2.IMWRITE_JPEG_QUALITY, 90]), 60), 3
    )
    out["baseline_jpeg_ms"] = jpeg_ms
    ratios = {}
    blur: dict[str, list[float]] = {}
    period_ns = SimConfig().frame_period_ns
    cases = {
        "s-no": (SimConfig(object="s", disturbance="no"), 30),
        "s-bubble": (SimConfig(object="s", disturbance="bubble"), 30),
        "l-with": (SimConfig(object="l", disturbance="with"), 30),
        "s-no-turn": (SimConfig(), 500),
        "s-no-turn-fx-off": (SimConfig(exposure_ms=0.0, gain_drift=0.0), 500),
    }
    for name, (cfg, yaw_stick) in cases.items():
        sim = Lockstep(cfg)
        sim.arm()
        sim.set_mode("ALT_HOLD")

        def closed(sim: Lockstep = sim, r: int = yaw_stick) -> None:
            sim.manual_control(50, -20, 520, r)
            sim.advance(period_ns)
            sim.render()
            sim.truth()

        for _ in range(15):
            closed()  # up to speed (the turn's blur is on from here)
        cpu = _cpu_ms(closed, FRAMES)
        wall = _wall_ms(closed, FRAMES)
        if name.startswith("s-no-turn"):
            blur[name] = [round(v, 2) for v in sim.world.blur_px()]
        ratios[name] = {
            "lockstep_frame_ms": round(cpu, 3),
            "realtime_ratio": round(period_ns / 1e6 / cpu, 2),
            "wall_frame_ms": round(wall, 3),
            "wall_realtime_ratio": round(period_ns / 1e6 / wall, 2),
        }
    out["lockstep"] = ratios
    out["blur_px"] = blur
    out["realtime_ratio_min"] = min(v["realtime_ratio"] for v in ratios.values())
    median_render = statistics.median(render.values())
    out["render_vs_jpeg"] = round(median_render / jpeg_ms, 2)
    return out


if __name__ == "__main__":
    print(json.dumps(run(), indent=2))
