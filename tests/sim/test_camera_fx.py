"""The camera as it is: seeded noise, motion blur from the vehicle's motion, gain drift."""

from __future__ import annotations

import math

import numpy as np
import pytest

from lockctl.sim.config import SimConfig
from lockctl.sim.physics import Thrust
from lockctl.sim.render.camera_fx import line_kernel
from lockctl.sim.world import World


def _turning(**kw: float) -> World:
    world = World(SimConfig(seed=1, **kw))
    world.step(0.4, Thrust(0.0, 0.0, 0.0, 0.15))  # a turn: the picture sweeps sideways
    return world


def _sharpness(img: np.ndarray) -> float:
    grey = img.astype(float).mean(axis=2)
    return float(np.abs(np.diff(grey, axis=1)).mean())


def test_line_kernel_is_a_normalised_segment() -> None:
    k = line_kernel(6.0, 0.0)
    assert k.sum() == pytest.approx(1.0)
    assert k.shape == (1, 7)  # the smallest box around it: filter2D pays for the area
    cols = np.nonzero(k.sum(axis=0) > 1e-6)[0]
    assert cols.max() - cols.min() in (6, 7)
    diag = line_kernel(3.0, 3.0)
    assert diag.shape == (5, 5) and diag[2, 2] > 0 and diag[0, 4] == 0 and diag[0, 0] > 0


def test_turning_blurs_sideways_and_no_exposure_does_not() -> None:
    sharp, blurred = _turning(exposure_ms=0.0), _turning()
    assert sharp.state == blurred.state  # like with like: the same pose and velocities
    dx, dy = blurred.blur_px()
    assert abs(dx) > 2.0 and abs(dy) < 0.5
    a, b = sharp.render(), blurred.render()
    assert _sharpness(b) < 0.85 * _sharpness(a)
    # vertical structure is not smeared the same way: rows keep their contrast better
    assert (
        np.abs(np.diff(b.astype(float), axis=0)).mean()
        > 0.8 * np.abs(np.diff(a.astype(float), axis=0)).mean()
    )
    # at rest nothing moves during the exposure: no blur at all
    still = World(SimConfig(seed=1, turbulence_mps=0.0, tether_length_m=0.0))
    assert still.blur_px() == (0.0, 0.0)


def test_gain_drifts_slowly_seeded_and_off_when_zero() -> None:
    a, b, c = (World(SimConfig(seed=s)).camera_fx for s in (3, 3, 4))
    times = np.arange(0.0, 120.0, 0.5)
    ga = np.array([a.gain_at(t) for t in times])
    assert np.array_equal(ga, [b.gain_at(t) for t in times])
    assert not np.allclose(ga, [c.gain_at(t) for t in times])
    assert 0.8 < ga.min() < 1.0 < ga.max() < 1.25  # 5 % (1 sigma)
    # slow: over half a second it changes far less than over minutes
    assert np.diff(ga).std() < 0.5 * ga.std()
    assert World(SimConfig(gain_drift=0.0)).camera_fx.gain_at(17.0) == 1.0


def test_sensor_noise_is_seeded() -> None:
    quiet = World(SimConfig(seed=0, noise_sigma=0.0)).render().astype(int)
    n0 = World(SimConfig(seed=0)).render().astype(int) - quiet
    n0b = World(SimConfig(seed=0)).render().astype(int) - quiet
    n1 = World(SimConfig(seed=1, current_mps=0.03)).render().astype(int)
    assert np.array_equal(n0, n0b)
    assert 1.5 < n0.std() < 5.0  # about the documented 2.5 grey levels
    assert not np.array_equal(n0 + quiet, n1)
    assert math.isfinite(float(n0.mean()))
