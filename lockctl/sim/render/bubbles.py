"""Disturbance ``bubble``: a pole sweeping in front of the camera, blowing bubbles.

As in the paper's second series, a person holds a pole into the water in front of the
vehicle and makes bubbles with it (air blown down the pole): the pole partly hides the
target as it sweeps, and the bubbles rising from its tip distort and hide parts of the
view.  Everything is a closed-form function of time and the seed: the pole follows a
sine sweep, and the bubbles are emitted in blocks of 0.25 s whose contents come from a
generator seeded by (seed, block), so render() at time t is the same however the world
was stepped to reach t.

The pole: a 32 mm grey tube from the surface down to 0.25 m below the start depth,
0.6 m in front of the start pose, sweeping +-0.45 m sideways with a 9 s period (the
target, 1.5 m away, is crossed twice a period).  Bubbles: 1.5-10 mm radius
(log-normal), rising at 0.18-0.35 m/s with a wobble, ~60 per second in gusts.

Severity (``SimConfig.severity`` in (0, 1], 1.0 the paper's protocol) scales the sweep's
amplitude (so, at the same period, its speed too) and the bubbles' emission rate.
"""

from __future__ import annotations

import dataclasses
import math
from typing import NamedTuple

import cv2
import numpy as np

from lockctl.geometry import Box
from lockctl.sim.render import objects as scene_objects

POLE_RADIUS = 0.016
POLE_AHEAD_M = 0.6
SWEEP_M = 0.45
SWEEP_PERIOD_S = 9.0
BLOCK_S = 0.25
MAX_LIFE_S = 8.0
_POLE_COLOR = (150.0, 150.0, 146.0)


class Bubbles(NamedTuple):
    """Emissions of one block: arrays of equal length."""

    t0: np.ndarray
    pos: np.ndarray  # (n, 3) start position
    vel: np.ndarray  # (n, 3) drift velocity (z: rise, negative)
    radius: np.ndarray
    wobble: np.ndarray  # (n, 3) amplitude, angular frequency, phase


class BubbleField:
    """The pole and its bubbles around a start pose (camera x, y, depth, looking along +x)."""

    def __init__(self, seed: int, start: tuple[float, float, float], severity: float = 1.0) -> None:
        self.seed = seed
        self.severity = float(severity)
        self.sweep_m = SWEEP_M * self.severity
        self.x = start[0] + POLE_AHEAD_M
        self.y0 = start[1]
        self.tip_z = start[2] + 0.25
        self.phase = float(np.random.default_rng([seed, 0xB0B]).uniform(0.0, 2.0 * math.pi))
        self._blocks: dict[int, Bubbles] = {}
        self._pole: scene_objects.Mesh | None = None
        self._joined: tuple[tuple[int, int], Bubbles] | None = None

    def pole_y(self, t_s: float | np.ndarray) -> float | np.ndarray:
        return self.y0 + self.sweep_m * np.sin(
            2.0 * math.pi * np.asarray(t_s) / SWEEP_PERIOD_S + self.phase
        )

    def pole_mesh(self, t_s: float) -> scene_objects.Mesh:
        """The pole at ``t_s``: the mesh built once at y = 0, shifted sideways.  Exactly the
        mesh built at y (a vertex is p0 + offset either way: 0 + o + y == y + o)."""
        if self._pole is None:
            b = scene_objects._Builder()
            b.prism(
                (self.x, 0.0, 0.0),
                (self.x, 0.0, self.tip_z),
                (POLE_RADIUS, POLE_RADIUS),
                sides=8,
                color=_POLE_COLOR,
                spec=0.3,
            )
            self._pole = b.build()
        vertices = self._pole.vertices.copy()
        vertices[:, 1] += float(self.pole_y(t_s))
        return dataclasses.replace(self._pole, vertices=vertices)

    def block(self, index: int) -> Bubbles:
        """The emissions of block ``index`` (cached: a frame needs the last MAX_LIFE_S)."""
        cached = self._blocks.get(index)
        if cached is None:
            cached = self._blocks[index] = self._make_block(index)
            for old in [k for k in self._blocks if k < index - 2 * MAX_LIFE_S / BLOCK_S]:
                del self._blocks[old]
        return cached

    def _make_block(self, index: int) -> Bubbles:
        rng = np.random.default_rng([self.seed, 0xB1B, index])
        t_mid = (index + 0.5) * BLOCK_S
        gust = 0.4 + 1.6 * max(0.0, math.sin(2.0 * math.pi * t_mid / 3.1)) ** 2
        n = int(rng.poisson(60.0 * self.severity * gust * BLOCK_S))
        t0 = index * BLOCK_S + rng.uniform(0.0, BLOCK_S, n)
        tip = np.stack(
            [np.full(n, self.x), np.asarray(self.pole_y(t0)), np.full(n, self.tip_z)], axis=1
        )
        offset = np.stack(
            [rng.uniform(-0.3, 0.05, n), rng.normal(0.0, 0.03, n), rng.normal(0.0, 0.02, n)],
            axis=1,
        )
        radius = np.clip(rng.lognormal(math.log(0.003), 0.5, n), 0.0015, 0.010)
        rise = np.clip(0.18 + 20.0 * radius, 0.18, 0.35)
        vel = np.stack([rng.normal(0.0, 0.03, n), rng.normal(0.0, 0.03, n), -rise], axis=1)
        wobble = np.stack(
            [rng.uniform(0.003, 0.02, n), rng.uniform(8.0, 25.0, n), rng.uniform(0, 6.3, n)],
            axis=1,
        )
        return Bubbles(t0, tip + offset, vel, radius, wobble)

    def bubbles_at(self, t_s: float) -> tuple[np.ndarray, np.ndarray]:
        """Positions (n, 3) and radii of the bubbles in the water at ``t_s``."""
        first = max(0, math.floor((t_s - MAX_LIFE_S) / BLOCK_S))
        last = math.floor(t_s / BLOCK_S)
        b = self._window(first, last)
        age = t_s - b.t0
        p = b.pos + b.vel * age[:, None]
        amp, w, ph = b.wobble[:, 0], b.wobble[:, 1], b.wobble[:, 2]
        p[:, 0] += amp * np.sin(w * age + ph)
        p[:, 1] += amp * np.cos(w * age + ph)
        alive = (age >= 0.0) & (p[:, 2] > 0.0)
        return p[alive], b.radius[alive]

    def _window(self, first: int, last: int) -> Bubbles:
        """Blocks ``first..last`` as one set of arrays, in block order (cached: the window
        moves every BLOCK_S).  The per-bubble arithmetic is elementwise, so doing it on the
        joined arrays gives the same numbers as block by block, in one pass."""
        key = (first, last)
        if self._joined is None or self._joined[0] != key:
            blocks = [self.block(i) for i in range(first, last + 1)]
            joined = Bubbles(
                *(np.concatenate([getattr(b, f) for b in blocks]) for f in Bubbles._fields)
            )
            self._joined = (key, joined)
        return self._joined[1]

    def pole_band(self, t_s: float, cam, intr) -> tuple[float, float, float, float] | None:
        """The pole's image band (u0, u1, v0, v1), None when it is behind the camera."""
        c, s = math.cos(cam.yaw), math.sin(cam.yaw)
        dx, dy = self.x - cam.x, float(self.pole_y(t_s)) - cam.y
        fwd = dx * c + dy * s
        if fwd <= 0.05:
            return None
        right = -dx * s + dy * c
        uc = intr.cx + intr.f * right / fwd
        half = intr.f * POLE_RADIUS / fwd
        v0 = intr.cy + intr.f * (0.0 - cam.z) / fwd
        v1 = intr.cy + intr.f * (self.tip_z - cam.z) / fwd
        return uc - half, uc + half, v0, v1

    def occlusion(self, box: Box, t_s: float, cam, intr) -> float:
        """Fraction of ``box`` hidden by the pole (bubbles only veil: not counted)."""
        band = self.pole_band(t_s, cam, intr)
        if band is None or box.area <= 0:
            return 0.0
        u0, u1, v0, v1 = band
        ix = max(0.0, min(u1, box.x + box.w) - max(u0, box.x))
        iy = max(0.0, min(v1, box.y + box.h) - max(v0, box.y))
        return ix * iy / box.area

    def draw_bubbles(self, img: np.ndarray, t_s: float, cam, intr) -> None:
        pos, rad = self.bubbles_at(t_s)
        if rad.size == 0:
            return
        c, s = math.cos(cam.yaw), math.sin(cam.yaw)
        dx, dy, dz = pos[:, 0] - cam.x, pos[:, 1] - cam.y, pos[:, 2] - cam.z
        fwd = dx * c + dy * s
        ok = fwd > 0.08
        fwd = np.where(ok, fwd, 1.0)
        u = intr.cx + intr.f * (-dx * s + dy * c) / fwd
        v = intr.cy + intr.f * dz / fwd
        r_px = intr.f * rad / fwd
        h, w = img.shape[:2]
        ok &= (u > -r_px) & (u < w + r_px) & (v > -r_px) & (v < h + r_px)
        order = np.argsort(-fwd)  # far bubbles first
        sel = order[ok[order]]
        # the circles' fixed-point figures for all bubbles at once (np.round rounds half to
        # even, as round() does: the same integers), then one cheap loop of drawing calls
        r = r_px[sel]
        cx, cy = u[sel] - 0.5, v[sel] - 0.5
        ints = (
            np.stack(
                [
                    np.round(cx * 16),
                    np.round(cy * 16),
                    np.maximum(np.round(r * 16), 16),
                    np.maximum(1, np.round(r / 4)),
                    np.round((cx - 0.35 * r) * 16),
                    np.round((cy - 0.35 * r) * 16),
                    np.maximum(np.round(r * 0.25 * 16), 8),
                ],
                axis=1,
            )
            .astype(np.int64)
            .tolist()
        )
        big = (r >= 2.0).tolist()
        lens = r >= 4.0
        for i, (x16, y16, r16, thick, hx16, hy16, hr16) in enumerate(ints):
            if lens[i]:
                self._lens(img, float(cx[i]), float(cy[i]), float(r[i]))
            rim = (232, 236, 228) if big[i] else (215, 220, 210)
            cv2.circle(img, (x16, y16), r16, rim, thick, cv2.LINE_AA, 4)
            cv2.circle(img, (hx16, hy16), hr16, (250, 252, 250), -1, cv2.LINE_AA, 4)

    @staticmethod
    def _lens(img: np.ndarray, cx: float, cy: float, r: float) -> None:
        """An air bubble is a diverging lens: inside it the view is shrunk and brightened."""
        h, w = img.shape[:2]
        ri = int(math.ceil(r))
        x0, y0 = int(cx) - ri, int(cy) - ri
        x1, y1 = x0 + 2 * ri + 1, y0 + 2 * ri + 1
        if x0 < 0 or y0 < 0 or x1 > w or y1 > h:
            return
        big = int(2 * ri)
        bx0, by0 = max(0, int(cx) - big), max(0, int(cy) - big)
        bx1, by1 = min(w, int(cx) + big + 1), min(h, int(cy) + big + 1)
        src = cv2.resize(img[by0:by1, bx0:bx1], (x1 - x0, y1 - y0), interpolation=cv2.INTER_AREA)
        src = cv2.addWeighted(src, 0.75, src, 0.0, 55.0)
        yy, xx = np.ogrid[y0:y1, x0:x1]
        inside = (xx - cx) ** 2 + (yy - cy) ** 2 <= r * r
        patch = img[y0:y1, x0:x1]
        patch[inside] = src[inside]
