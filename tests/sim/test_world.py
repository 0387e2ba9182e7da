"""World: determinism, rendering, the truth box against the drawn target, disturbances."""

from __future__ import annotations

import math

import numpy as np
import pytest

from lockctl.errors import LockctlError
from lockctl.sim.config import SimConfig
from lockctl.sim.disturbance import PHASES
from lockctl.sim.physics import NEUTRAL_THRUST, Thrust
from lockctl.sim.world import World

DT = 0.01
# still water: no turbulence and no tether, for the tests of the pushes' own geometry
CALM = {"turbulence_mps": 0.0, "tether_length_m": 0.0}


def _run(world: World, seconds: float, thrust: Thrust = NEUTRAL_THRUST) -> None:
    for _ in range(round(seconds / DT)):
        world.step(DT, thrust)


def test_frame_shape_and_render_changes_nothing() -> None:
    world = World(SimConfig(width=320, height=240))
    first = world.render()
    assert first.shape == (240, 320, 3) and first.dtype == np.uint8
    assert np.array_equal(first, world.render())
    assert world.time_ns == 0
    world.step(0.5, Thrust())
    assert world.time_ns == 500_000_000
    assert not np.array_equal(first, world.render())  # caustics, noise and drift moved


@pytest.mark.parametrize("disturbance", ["no", "bubble", "with"])
def test_same_seed_same_frames_other_seed_differs(disturbance: str) -> None:
    thrust = Thrust(0.05, -0.03, 0.02, 0.04)
    a, b, c = (World(SimConfig(disturbance=disturbance, seed=s)) for s in (7, 7, 8))
    for _ in range(3):
        for w in (a, b, c):
            _run(w, 2.0, thrust)
        fa, fb, fc = a.render(), b.render(), c.render()
        assert np.array_equal(fa, fb)
        assert a.truth() == b.truth()
        assert not np.array_equal(fa, fc)
    assert a.state != c.state  # the seeded current moved them differently


def test_stepping_pattern_does_not_matter() -> None:
    coarse, fine = World(SimConfig(seed=3)), World(SimConfig(seed=3))
    thrust = Thrust(0.2, 0.1, 0.0, 0.1)
    for _ in range(20):
        coarse.step(0.05, thrust)
    for _ in range(200):
        fine.step(0.005, thrust)
    assert coarse.time_ns == fine.time_ns
    assert coarse.state == fine.state
    assert np.array_equal(coarse.render(), fine.render())


@pytest.mark.parametrize("obj", ["s", "l"])
@pytest.mark.parametrize("thrust", [Thrust(), Thrust(0.0, 0.3, 0.0, 0.0), Thrust(0, 0, 0, 0.03)])
def test_truth_box_matches_the_drawn_target(obj: str, thrust: Thrust) -> None:
    # no noise and no motion blur: the drawn pixels are the geometry at the frame instant
    world = World(SimConfig(object=obj, noise_sigma=0.0, exposure_ms=0.0))
    _run(world, 0.6, thrust)
    truth = world.truth()
    assert truth.visible and truth.box is not None
    with_target = world.render().astype(int)
    without = world.render(show_target=False).astype(int)
    ys, xs = np.nonzero(np.abs(with_target - without).max(axis=2) > 3)
    drawn = (xs.min(), ys.min(), xs.max() + 1, ys.max() + 1)
    box = truth.box
    expected = (box.x, box.y, box.x + box.w, box.y + box.h)
    # anti-aliased edges spread ~1 px: the drawn pixels sit within 2.5 px of the box
    for got, want in zip(drawn, expected, strict=True):
        assert abs(got - want) <= 2.5, (drawn, expected)
    assert box.w > 60 and box.h > 60


def test_target_starts_centred_and_leaves_when_turned_away() -> None:
    for obj in ("s", "l"):
        world = World(SimConfig(object=obj))
        box = world.truth().box
        assert box is not None
        assert abs(box.cx - 320) < 10 and abs(box.cy - 240) < 10
    world = World(SimConfig())
    world.vehicle.state = world.vehicle.state._replace(yaw=math.pi)
    truth = world.truth()
    assert truth.box is None and not truth.visible


def test_box_is_clipped_to_the_frame() -> None:
    world = World(SimConfig())
    world.vehicle.state = world.vehicle.state._replace(yaw=math.radians(38.0))
    truth = world.truth()
    assert truth.box is not None and truth.box.x == 0.0
    assert truth.box.inside(640, 480)
    assert not truth.visible  # most of it is out of the frame


def _pose(world: World) -> tuple[float, float, float, float]:
    s = world.state
    return s.x, s.y, s.z, math.degrees(s.yaw)


def _push_moves(world: World, index: int) -> tuple[float, ...]:
    """Pose change over one push (from its start to its end), stepping with no thrust."""
    push = world.disturbance.pushes[index]
    _run(world, push.start_ns / 1e9 - world.time_ns / 1e9)
    before = _pose(world)
    _run(world, (push.end_ns - push.start_ns) / 1e9)
    return tuple(b - a for a, b in zip(before, _pose(world), strict=True))


def test_push_sequence_and_phases_in_truth() -> None:
    world = World(SimConfig(disturbance="with"))
    pushes = world.disturbance.pushes
    assert tuple(p.phase for p in pushes) == PHASES
    seen = []
    while world.time_ns < world.disturbance_end_ns + 1_000_000_000:
        world.step(0.05, Thrust())
        phase = world.truth().phase
        if phase and (not seen or seen[-1] != phase):
            seen.append(phase)
    assert tuple(seen) == PHASES
    calm = World(SimConfig(disturbance="no"))
    for _ in range(200):
        calm.step(0.25, Thrust())
        assert calm.truth().phase == ""


@pytest.mark.parametrize(
    ("index", "axis", "sign"),
    [(0, 3, 1), (2, 0, 1), (4, 1, 1), (6, 2, -1)],  # yaw+ right, surge+ fwd, sway+ right, up
)
def test_each_push_moves_the_vehicle_the_documented_way(index: int, axis: int, sign: int) -> None:
    world = World(SimConfig(disturbance="with", buoyancy_n=0.0, **CALM))
    size = 30.0 if axis == 3 else 0.30
    plus = _push_moves(world, index)
    assert sign * plus[axis] == pytest.approx(size, rel=0.1), plus
    others = [abs(v) for k, v in enumerate(plus[:3]) if k != axis]
    assert max(others) < 0.05, plus  # the current drifts it a little meanwhile
    rest = _pose(world)
    _run(world, 2.0)  # the pole let go with the vehicle at rest: it stays
    assert abs(_pose(world)[axis] - rest[axis]) < 0.1 * size
    minus = _push_moves(world, index + 1)
    assert -sign * minus[axis] == pytest.approx(size, rel=0.1), minus


def test_pushes_overpower_full_opposing_thrust() -> None:
    world = World(SimConfig(disturbance="with", buoyancy_n=0.0))
    push = world.disturbance.pushes[2]  # surge+
    _run(world, push.start_ns / 1e9)
    x0 = world.state.x
    _run(world, (push.end_ns - push.start_ns) / 1e9, Thrust(-1.0, 0.0, 0.0, 0.0))
    assert 0.24 < world.state.x - x0 < 0.31


def test_bubble_pole_crosses_and_hides_part_of_the_target() -> None:
    world = World(SimConfig(disturbance="bubble"))
    calm = World(SimConfig(disturbance="no"))
    hidden = []
    for _ in range(40):  # one sweep period and a half, every 0.25 s
        world.step(0.25, Thrust())
        calm.step(0.25, Thrust())
        t = world.time_ns / 1e9
        box = world.truth().box
        assert box is not None
        hidden.append(world.bubbles.occlusion(box, t, world.camera(), world.scene.intr))
        assert world.truth().phase == ("pole" if hidden[-1] > 0 else "")
        assert world.truth().box == calm.truth().box  # bubbles do not move the vehicle
    assert max(hidden) > 0.1 and min(hidden) == 0.0
    diff = np.abs(world.render().astype(int) - calm.render().astype(int)).max(axis=2)
    assert (diff > 30).sum() > 200  # pole and bubbles are drawn


def test_bad_disturbance_is_one_line_error() -> None:
    world = World(SimConfig())
    with pytest.raises(LockctlError, match="unknown disturbance"):
        world.set_disturbance("storm")
    with pytest.raises(LockctlError, match="dt"):
        world.step(-1.0, Thrust())
    with pytest.raises(LockctlError, match="unknown object"):
        SimConfig(object="x")


_FRAME_HASH = """
import hashlib
from lockctl.sim.config import SimConfig
from lockctl.sim.physics import Thrust
from lockctl.sim.world import World
w = World(SimConfig(object="l", disturbance="bubble", seed=9))
for _ in range(50):
    w.step(0.04, Thrust(0.1, 0.05, 0.0, 0.02))
print(hashlib.sha256(w.render().tobytes()).hexdigest(), repr(w.truth()))
"""


def test_frames_are_the_same_in_another_process() -> None:
    import hashlib
    import subprocess
    import sys

    world = World(SimConfig(object="l", disturbance="bubble", seed=9))
    for _ in range(50):
        world.step(0.04, Thrust(0.1, 0.05, 0.0, 0.02))
    here = f"{hashlib.sha256(world.render().tobytes()).hexdigest()} {world.truth()!r}"
    out = subprocess.run(
        [sys.executable, "-c", _FRAME_HASH], capture_output=True, text=True, check=True, timeout=60
    )
    assert out.stdout.strip() == here


def test_frames_do_not_depend_on_opencv_threads() -> None:
    import cv2

    threads = cv2.getNumThreads()
    frames = []
    try:
        for n in (1, 2):
            cv2.setNumThreads(n)
            world = World(SimConfig(disturbance="bubble", seed=2))
            _run(world, 1.5, Thrust(0.05, 0.02, 0.0, 0.01))
            frames.append(world.render())
    finally:
        cv2.setNumThreads(threads)
    assert np.array_equal(frames[0], frames[1])
