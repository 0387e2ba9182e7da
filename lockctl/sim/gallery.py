"""Write a gallery of simulator frames: each object, each disturbance, before and after.

Usage: ``python -m lockctl.sim.gallery docs/sim [--seed N]``

Files (``OBJ`` is ``s`` or ``l``):
- ``OBJ-no-start.png``: the start pose, as the operator frames the target;
- ``OBJ-no-drift.png``: 30 s later with no thrust: the slow current moved the vehicle;
- ``OBJ-bubble-pole.png``: the pole in front of the target (the moment it hides most);
- ``OBJ-bubble-gust.png``: a gust of bubbles rising in front of the lens;
- ``OBJ-with-PUSH.png`` for PUSH in yaw+, surge+, sway+, heave+: the view 2 s after the
  push ended, with no thrust (a passive vehicle), so the push's effect is what shows;
- ``OBJ-truth.png``: the start frame with the ground-truth box drawn in red.

The vehicle is passive (zero thrust, zero net buoyancy) so that each picture shows the
disturbance alone; in a locking run the controller would be pushing back.
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import replace
from pathlib import Path

import cv2
import numpy as np

from lockctl.errors import LockctlError
from lockctl.sim.config import SimConfig
from lockctl.sim.physics import NEUTRAL_THRUST
from lockctl.sim.world import World

_DT = 0.02
_SEC = 1_000_000_000


def _advance_to(world: World, t_ns: int) -> None:
    while world.time_ns < t_ns:
        world.step(min(_DT, (t_ns - world.time_ns) / 1e9), NEUTRAL_THRUST)


def _write(folder: Path, name: str, img: np.ndarray, written: list[Path]) -> None:
    path = folder / name
    if not cv2.imwrite(str(path), img, [cv2.IMWRITE_PNG_COMPRESSION, 9]):
        msg = f"cannot write {path}"
        raise LockctlError(msg)
    written.append(path)


def _pole_moment(world: World, until_s: float) -> int:
    """The time (ns) within the first ``until_s`` at which the pole hides most of the target."""
    best, best_t = -1.0, 0
    probe = World(world.config)
    while probe.time_ns < until_s * _SEC:
        probe.step(0.1, NEUTRAL_THRUST)
        box = probe.scene.target_box(probe.camera())
        if box is None:
            continue
        hidden = probe.bubbles.occlusion(box, probe.time_ns / 1e9, probe.camera(), probe.scene.intr)
        if hidden > best:
            best, best_t = hidden, probe.time_ns
    return best_t


def make_gallery(folder: Path, seed: int = 0) -> list[Path]:
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        msg = f"cannot create {folder}: {exc.strerror}"
        raise LockctlError(msg) from exc
    written: list[Path] = []
    for obj in ("s", "l"):
        base = SimConfig(object=obj, seed=seed, buoyancy_n=0.0)
        world = World(replace(base, disturbance="no"))
        _advance_to(world, _SEC // 2)
        start = world.render()
        _write(folder, f"{obj}-no-start.png", start, written)
        truth = world.truth()
        boxed = start.copy()
        if truth.box is not None:
            b = truth.box
            cv2.rectangle(
                boxed,
                (round(b.x), round(b.y)),
                (round(b.x + b.w), round(b.y + b.h)),
                (0, 0, 255),
                2,
            )
        _write(folder, f"{obj}-truth.png", boxed, written)
        _advance_to(world, 30 * _SEC)
        _write(folder, f"{obj}-no-drift.png", world.render(), written)

        world = World(replace(base, disturbance="bubble"))
        moment = _pole_moment(world, 9.0)
        _advance_to(world, moment)
        _write(folder, f"{obj}-bubble-pole.png", world.render(), written)
        _advance_to(world, world.time_ns + 3 * _SEC)
        _write(folder, f"{obj}-bubble-gust.png", world.render(), written)

        world = World(replace(base, disturbance="with"))
        for push in world.disturbance.pushes:
            if push.phase.endswith("+"):
                _advance_to(world, push.end_ns + 2 * _SEC)
                _write(folder, f"{obj}-with-{push.phase}.png", world.render(), written)
    return written


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m lockctl.sim.gallery", description=__doc__.splitlines()[0]
    )
    parser.add_argument("folder", type=Path, help="where to write the PNG files, e.g. docs/sim")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    try:
        written = make_gallery(args.folder, args.seed)
    except LockctlError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    for path in written:
        print(path)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
