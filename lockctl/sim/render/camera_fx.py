"""The camera as it is: motion blur during the exposure and a slowly drifting exposure gain.

Applied to the rendered frame before the sensor noise (``Scene.finish``) and the
compression (JPEG in the bench, H.264 in ``rovlock sim``), in the order light goes
through the camera:

- **Exposure gain drift.** The BlueROV2's Low-Light HD camera runs its own auto
  exposure and gain.  Under the pool's changing light (caustics, the vehicle's own
  lights, turning towards brighter or darker walls) it hunts slowly: the frame's
  brightness is multiplied by ``exp(gain_drift x(t))`` with x a seeded unit
  Gauss-Markov process of time constant ``gain_drift_tau_s`` over 0.001-0.5 Hz (an
  auto-exposure loop steps a few times a second, smoothly) (:mod:`lockctl.sim.signals`).
- **Motion blur.** The sensor integrates over ``exposure_ms``, centred on the frame's
  instant (so the truth box is the geometry at mid-exposure).  Over it the picture
  moves by the camera's rotation, f r t_e pixels sideways, and by its translation,
  f v t_e / Z sideways and f w t_e / Z vertically, with v the camera's lateral velocity
  (sway plus the yaw rate times its offset ahead of the yaw axis), w the heave rate and
  Z the distance to the target (the background is farther and moves less: the target
  is what a tracker follows).  Surge (a zoom) is not blurred.  The blur is a line
  kernel of that length and direction, anti-aliased, applied when it is at least half
  a pixel long.

Both are functions of the seed, the time and the vehicle's true velocities only, so
``World.render()`` stays a pure function of the state.
"""

from __future__ import annotations

import math

import cv2
import numpy as np

from lockctl.sim.config import SimConfig
from lockctl.sim.signals import SpectralProcess, gauss_markov

MIN_BLUR_PX = 0.5
MAX_BLUR_PX = 40.0


def line_kernel(dx: float, dy: float) -> np.ndarray:
    """A normalised anti-aliased line segment from -(dx, dy)/2 to +(dx, dy)/2 (pixels), in
    the smallest odd-sized box around it (filter2D's cost is the kernel's area)."""
    length = math.hypot(dx, dy)
    hx = int(math.ceil(abs(dx) / 2.0)) + 1
    hy = int(math.ceil(abs(dy) / 2.0)) + 1
    kernel = np.zeros((2 * hy + 1, 2 * hx + 1), np.float32)
    n = max(2, int(math.ceil(length * 4.0)) + 1)
    s = np.linspace(-0.5, 0.5, n)
    x, y = hx + s * dx, hy + s * dy
    x0, y0 = np.floor(x).astype(int), np.floor(y).astype(int)
    fx, fy = x - x0, y - y0
    np.add.at(kernel, (y0, x0), (1 - fx) * (1 - fy))
    np.add.at(kernel, (y0, x0 + 1), fx * (1 - fy))
    np.add.at(kernel, (y0 + 1, x0), (1 - fx) * fy)
    np.add.at(kernel, (y0 + 1, x0 + 1), fx * fy)
    kernel /= kernel.sum()
    # drop empty border rows and columns symmetrically (the kernel stays centred)
    while kernel.shape[0] > 1 and not kernel[0].any() and not kernel[-1].any():
        kernel = kernel[1:-1]
    while kernel.shape[1] > 1 and not kernel[:, 0].any() and not kernel[:, -1].any():
        kernel = kernel[:, 1:-1]
    return np.ascontiguousarray(kernel)


class CameraEffects:
    """Gain drift and motion blur of one session's camera (see the module doc)."""

    def __init__(self, config: SimConfig, focal_px: float) -> None:
        self.exposure_s = config.exposure_ms / 1000.0
        self.focal_px = focal_px
        self.drift = float(config.gain_drift)
        rng = np.random.default_rng([config.seed, 0xCA3])
        self.gain = SpectralProcess(
            rng, [gauss_markov(config.gain_drift_tau_s)], [1.0], (1e-3, 0.5), n=32
        )

    def gain_at(self, t_s: float) -> float:
        """The exposure gain at ``t_s`` (1.0: nominal)."""
        if self.drift == 0.0:
            return 1.0
        return math.exp(self.drift * float(self.gain.value(t_s)[0]))

    def blur_px(self, r: float, v_cam: float, w: float, distance_m: float) -> tuple[float, float]:
        """The picture's motion (dx, dy) in pixels over the exposure."""
        z = max(distance_m, 0.3)
        dx = self.focal_px * self.exposure_s * (r + v_cam / z)
        dy = self.focal_px * self.exposure_s * (w / z)
        return dx, dy

    def apply(self, img: np.ndarray, t_s: float, blur: tuple[float, float]) -> np.ndarray:
        """Gain then blur, on a BGR uint8 frame; returns the frame (maybe a new array)."""
        g = self.gain_at(t_s)
        if g != 1.0:
            cv2.convertScaleAbs(img, dst=img, alpha=g)
        dx, dy = blur
        length = math.hypot(dx, dy)
        if self.exposure_s > 0.0 and length >= MIN_BLUR_PX:
            scale = min(1.0, MAX_BLUR_PX / length)
            img = cv2.filter2D(
                img, -1, line_kernel(dx * scale, dy * scale), borderType=cv2.BORDER_REPLICATE
            )
        return img
