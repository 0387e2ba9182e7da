"""Generated frames: a textured target moving over a textured background, with truth."""

from __future__ import annotations

import math

import cv2
import numpy as np

from lockctl.geometry import Box


def _texture(rng: np.random.Generator, h: int, w: int, blur: int, lo: int, hi: int) -> np.ndarray:
    noise = rng.integers(0, 256, (h, w, 3), dtype=np.uint8)
    if blur > 1:
        noise = cv2.GaussianBlur(noise, (0, 0), blur)
    norm = cv2.normalize(noise, None, lo, hi, cv2.NORM_MINMAX)
    return norm.astype(np.uint8)


class MovingTarget:
    """``n`` frames of ``width`` x ``height``; the target (``size`` px square) moves on a
    Lissajous path of ``amp`` px around the frame centre, at most ~``amp*2*pi/period`` px a
    frame.  ``box(i)`` is the true box in frame i (integer pixels, where it is pasted)."""

    def __init__(
        self,
        *,
        width: int = 640,
        height: int = 480,
        size: int = 90,
        amp: float = 60.0,
        period: int = 120,
        n: int = 60,
        noise: float = 6.0,
        seed: int = 7,
    ) -> None:
        rng = np.random.default_rng(seed)
        self.noise, self.seed = noise, seed
        self.width, self.height, self.size, self.n = width, height, size, n
        self.amp, self.period = amp, period
        # low-contrast, coarse background; high-contrast, finer target texture
        self.background = _texture(rng, height, width, 6, 40, 110)
        self.target = _texture(rng, size, size, 2, 0, 255)
        cv2.rectangle(self.target, (0, 0), (size - 1, size - 1), (255, 255, 255), 3)

    def box(self, i: int) -> Box:
        t = 2.0 * math.pi * i / self.period
        cx = self.width / 2 + self.amp * math.sin(t)
        cy = self.height / 2 + 0.6 * self.amp * math.sin(2 * t)
        return Box(
            float(round(cx - self.size / 2)),
            float(round(cy - self.size / 2)),
            float(self.size),
            float(self.size),
        )

    def frame(self, i: int) -> np.ndarray:
        out = self.background.copy()
        b = self.box(i)
        x, y = int(b.x), int(b.y)
        out[y : y + self.size, x : x + self.size] = self.target
        if self.noise > 0:  # camera noise, seeded per frame so frames are reproducible
            rng = np.random.default_rng((self.seed, i))
            noisy = out.astype(np.float32) + rng.normal(0.0, self.noise, out.shape)
            out = np.clip(noisy, 0, 255).astype(np.uint8)
        return out

    def frames(self) -> list[np.ndarray]:
        return [self.frame(i) for i in range(self.n)]
