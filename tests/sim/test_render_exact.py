"""The render's shortcuts give exactly the pixels of the straightforward way."""

from __future__ import annotations

import cv2
import numpy as np

from lockctl.sim.config import SimConfig
from lockctl.sim.physics import Thrust
from lockctl.sim.render.scene import _CAUSTIC_PAD, Scene, _wrap
from lockctl.sim.world import World


def test_wrapped_caustic_coordinates_sample_like_border_wrap() -> None:
    """Coordinates as large as a 60 s run makes them, fractions on remap's 1/32 grid and off it."""
    scene = Scene(SimConfig())
    rng = np.random.default_rng(7)
    frame = scene.caustic[5]
    u = rng.uniform(0.0, 3000.0, (120, 160)).astype(np.float32)
    v = rng.uniform(0.0, 3000.0, (120, 160)).astype(np.float32)
    u[0, :32] = 255.0 + np.arange(32, dtype=np.float32) / 32  # up to the period's edge
    v[1, :8] = np.float32(256.0 * 7 - 1e-3)
    want = cv2.remap(frame, u, v, cv2.INTER_LINEAR, borderMode=cv2.BORDER_WRAP)
    padded = scene._caustic_pad[5]
    assert padded.shape == (256 + _CAUSTIC_PAD, 256 + _CAUSTIC_PAD)
    got = cv2.remap(
        padded,
        _wrap(u.copy(), 256),
        _wrap(v.copy(), 256),
        cv2.INTER_LINEAR,
        borderMode=cv2.BORDER_REPLICATE,
    )
    assert np.array_equal(got, want)


def test_bgra_atlas_samples_like_bgr() -> None:
    scene = Scene(SimConfig())
    rng = np.random.default_rng(3)
    h, w = scene.atlas.image.shape[:2]
    u = rng.uniform(0.0, w - 1.0, (240, 320)).astype(np.float32)
    v = rng.uniform(0.0, h - 1.0, (240, 320)).astype(np.float32)
    want = cv2.remap(scene.atlas.image, u, v, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
    four = cv2.remap(scene._atlas_bgra, u, v, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
    assert np.array_equal(cv2.cvtColor(four, cv2.COLOR_BGRA2BGR), want)


def test_pole_mesh_shifted_is_the_mesh_built_in_place() -> None:
    from lockctl.sim.render import objects as scene_objects
    from lockctl.sim.render.bubbles import _POLE_COLOR, POLE_RADIUS

    world = World(SimConfig(disturbance="bubble", seed=2))
    field = world.bubbles
    for t in (0.0, 1.3, 4.7, 40.1):
        got = field.pole_mesh(t)
        y = float(field.pole_y(t))
        b = scene_objects._Builder()
        b.prism(
            (field.x, y, 0.0),
            (field.x, y, field.tip_z),
            (POLE_RADIUS, POLE_RADIUS),
            sides=8,
            color=_POLE_COLOR,
            spec=0.3,
        )
        want = b.build()
        assert np.array_equal(got.vertices, want.vertices)
        assert np.array_equal(got.normals, want.normals)
        assert np.array_equal(got.faces, want.faces)


def test_bubbles_joined_window_gives_the_per_block_positions() -> None:
    world = World(SimConfig(disturbance="bubble", seed=4))
    field = world.bubbles
    world.step(12.0, Thrust())
    for t in (0.1, 3.3, 8.6, 12.0, 12.01):
        pos, rad = field.bubbles_at(t)
        want_p, want_r = [], []
        first = max(0, int(np.floor((t - 8.0) / 0.25)))
        for i in range(first, int(np.floor(t / 0.25)) + 1):
            b = field.block(i)
            age = t - b.t0
            p = b.pos + b.vel * age[:, None]
            p[:, 0] += b.wobble[:, 0] * np.sin(b.wobble[:, 1] * age + b.wobble[:, 2])
            p[:, 1] += b.wobble[:, 0] * np.cos(b.wobble[:, 1] * age + b.wobble[:, 2])
            alive = (age >= 0.0) & (p[:, 2] > 0.0)
            want_p.append(p[alive])
            want_r.append(b.radius[alive])
        assert np.array_equal(pos, np.concatenate(want_p))
        assert np.array_equal(rad, np.concatenate(want_r))
        assert rad.size > 0 or t < 0.5
