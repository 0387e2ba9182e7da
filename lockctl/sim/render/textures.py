"""Textures of the pool, made once per process: tiles, lane lines, dirt, caustics, noise.

The pool is the same pool for every seed (a fixed texture seed): a seed changes the
water (current, bubbles, sensor noise), not the building.  All textures are made with
numpy at start-up (about 0.1 s) and cached, so that render() only samples them.

Atlas layout (one BGR uint8 image, ``PPM`` texels per metre, u right, v down):

    rows [0, Wp)           floor      u = x, v = y + W/2
    rows [Wp, 2Wp)         surface    u = x, v = y + W/2
    rows [2Wp, 2Wp+Dp)     wall y=-W/2 (left)   u = x, v = z
    rows [.., +Dp)         wall y=+W/2 (right)  u = x, v = z
    rows [.., +Dp)         wall x=L (far end) at u = y + W/2; wall x=0 at u = W + y + W/2

with W the pool width, L its length, D its depth and ``Xp = X * PPM``.
"""

from __future__ import annotations

import functools
from typing import NamedTuple

import cv2
import numpy as np

PPM = 64  # texels per metre: ~2 texels per background pixel at 2 m, water blurs the rest
TILE_M = 0.2  # pool tile pitch
GROUT_M = 0.018
_TEXTURE_SEED = 20_240_501


class PoolSize(NamedTuple):
    length: float  # x, m
    width: float  # y, m (centred on y = 0)
    depth: float  # z, m (surface at z = 0)


class Atlas(NamedTuple):
    image: np.ndarray  # (rows, cols, 3) uint8 BGR
    floor_v0: int
    surface_v0: int
    left_v0: int
    right_v0: int
    end_v0: int
    near_u0: int  # u offset of the x = 0 wall inside the end-wall band


def _tileable_noise(size: int, scale: float, rng: np.random.Generator) -> np.ndarray:
    """Band-limited noise, periodic on a ``size`` square, zero mean, unit std."""
    white = rng.standard_normal((size, size))
    f = np.fft.fftfreq(size)
    k = np.hypot(*np.meshgrid(f, f, indexing="ij")) * size
    band = np.exp(-((k - scale) ** 2) / (2.0 * (0.35 * scale) ** 2))
    field = np.real(np.fft.ifft2(np.fft.fft2(white) * band))
    return ((field - field.mean()) / (field.std() + 1e-12)).astype(np.float32)


def _tiles(width_m: float, height_m: float, rng: np.random.Generator) -> np.ndarray:
    """Pale blue glazed tiles with grout, per-tile shade, low-frequency dirt (BGR float)."""
    w, h = round(width_m * PPM), round(height_m * PPM)
    u = (np.arange(w) + 0.5) / PPM
    v = (np.arange(h) + 0.5) / PPM
    iu, iv = np.floor(u / TILE_M).astype(int), np.floor(v / TILE_M).astype(int)
    gu = (u % TILE_M) < GROUT_M
    gv = (v % TILE_M) < GROUT_M
    shade = rng.normal(0.0, 7.0, (iv.max() + 1, iu.max() + 1))[iv[:, None], iu[None, :]]
    base = np.array([214.0, 206.0, 180.0])  # BGR: white glaze tinted by the water
    img = np.empty((h, w, 3), np.float32)
    img[:] = base
    img += shade[:, :, None]
    grout = gv[:, None] | gu[None, :]
    img[grout] = (150.0, 146.0, 128.0)
    big = cv2.resize(_tileable_noise(128, 3.0, rng), (w, h), interpolation=cv2.INTER_CUBIC)
    img *= (1.0 - 0.06 * np.clip(big, -2.0, 2.0))[:, :, None]
    return img


def _stripe(img: np.ndarray, u0: float, u1: float, v0: float, v1: float) -> None:
    """Paint a dark blue lane marking (metres in texture coordinates)."""
    a, b = round(u0 * PPM), round(u1 * PPM)
    c, d = round(v0 * PPM), round(v1 * PPM)
    img[max(c, 0) : max(d, 0), max(a, 0) : max(b, 0)] = (118.0, 62.0, 24.0)


def _label(img: np.ndarray, text: str, u_m: float, v_m: float) -> None:
    """Depth markings on the walls, as painted on real pools."""
    mask = np.zeros(img.shape[:2], np.uint8)
    cv2.putText(
        mask,
        text,
        (round(u_m * PPM), round(v_m * PPM)),
        cv2.FONT_HERSHEY_SIMPLEX,
        0.9,
        255,
        3,
        cv2.LINE_AA,
    )
    alpha = (mask.astype(np.float32) / 255.0)[:, :, None]
    img *= 1.0 - alpha
    img += alpha * np.array((60.0, 40.0, 20.0), np.float32)


@functools.lru_cache(maxsize=4)
def make_atlas(pool: PoolSize) -> Atlas:
    rng = np.random.default_rng(_TEXTURE_SEED)
    L, W, D = pool
    floor = _tiles(L, W, rng)
    for y in (-W / 4.0, W / 4.0):  # two lanes, their lines a quarter width off the axis
        _stripe(floor, 1.0, L - 1.0, y + W / 2 - 0.125, y + W / 2 + 0.125)
        _stripe(floor, 1.0, 1.25, y + W / 2 - 0.5, y + W / 2 + 0.5)
        _stripe(floor, L - 1.25, L - 1.0, y + W / 2 - 0.5, y + W / 2 + 0.5)
    surface = np.empty_like(floor)
    surface[:] = (236.0, 232.0, 205.0)
    left, right = _tiles(L, D, rng), _tiles(L, D, rng)
    for x in np.arange(2.0, L - 1.0, 4.0):
        _label(left, f"{D:.1f}m", x, 0.45)
        _label(right, f"{D:.1f}m", x, 0.45)
    end = _tiles(2.0 * W, D, rng)
    for y in (-W / 4.0, W / 4.0):
        for off in (0.0, W):  # the lane targets on both end walls
            _stripe(end, off + y + W / 2 - 0.125, off + y + W / 2 + 0.125, 0.6, D)
            _stripe(end, off + y + W / 2 - 0.5, off + y + W / 2 + 0.5, 0.45, 0.7)
    # a waterline band of darker tiles, as most pools have just under the surface
    for img in (left, right, end):
        img[: round(0.12 * PPM)] *= 0.55
    rows = [floor, surface, left, right, end]
    cols = max(r.shape[1] for r in rows)
    out = np.zeros((sum(r.shape[0] for r in rows), cols, 3), np.float32)
    offsets = []
    v = 0
    for r in rows:
        out[v : v + r.shape[0], : r.shape[1]] = r
        offsets.append(v)
        v += r.shape[0]
    image = np.clip(out, 0, 255).astype(np.uint8)
    f0, s0, l0, r0, e0 = offsets
    return Atlas(image, f0, s0, l0, r0, e0, near_u0=round(W * PPM))


CAUSTIC_FRAMES = 32
CAUSTIC_PERIOD_S = 6.0


@functools.lru_cache(maxsize=2)
def caustic_frames(size: int = 256, count: int = CAUSTIC_FRAMES) -> np.ndarray:
    """A looping animation of a periodic web of bright caustic lines, uint8 (count, size, size).

    Frame k is the web of cos(a) n1 + sin(a) n2 with a = 2 pi k / count: two noise fields
    blended round a circle, so the pattern writhes and comes back after a period.
    """
    rng = np.random.default_rng(_TEXTURE_SEED + 1)
    n1, n2 = _tileable_noise(size, 5.0, rng), _tileable_noise(size, 5.0, rng)
    out = np.empty((count, size, size), np.uint8)
    for k in range(count):
        a = 2.0 * np.pi * k / count
        n = np.cos(a) * n1 + np.sin(a) * n2
        web = np.clip(1.0 - np.abs(n) * 1.6, 0.0, 1.0) ** 3
        out[k] = np.clip(web * 255.0, 0, 255).astype(np.uint8)
    return out


class NoiseBank(NamedTuple):
    """Sensor noise: positive and negative parts, larger than a frame, sliced per frame."""

    plus: np.ndarray
    minus: np.ndarray
    margin: int


@functools.lru_cache(maxsize=4)
def noise_bank(width: int, height: int, sigma: float, seed: int = 0) -> NoiseBank:
    """The sensor's noise, seeded: a frame takes a slice of it at an offset of its own."""
    margin = 64
    rng = np.random.default_rng([_TEXTURE_SEED + 2, seed])
    noise = rng.normal(0.0, sigma, (height + margin, width + margin, 3)).astype(np.float32)
    # a little spatial correlation, like a real sensor after demosaicing and H.264
    noise = cv2.GaussianBlur(noise, (3, 3), 0.6) * 1.6
    plus = np.clip(noise, 0, 255).astype(np.uint8)
    minus = np.clip(-noise, 0, 255).astype(np.uint8)
    return NoiseBank(plus, minus, margin)


def vignette(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Light fall-off to the corners at normalised image coordinates (u, v) = (x, y) / f:
    cos^3 of the off-axis angle, softened (a dome port and the lights' beam)."""
    cos = 1.0 / np.sqrt(1.0 + u * u + v * v)
    return 0.35 + 0.65 * cos**3
