"""Seeded random signals of time for the simulator's water and sensors.

Everything the world does must be a function of the seed and the time, whatever steps
the caller takes (see world.py), so the random processes here are closed-form:

- :class:`SpectralProcess`: channels of band-limited Gaussian-like noise, each a sum of
  ``n`` cosines whose amplitudes follow a one-sided power spectral density S(f) over a
  band (random-phase spectral synthesis, Shinozuka & Deodatis 1991, "Simulation of
  stochastic processes by spectral representation", Appl. Mech. Rev. 44(4)).  One
  frequency per log-spaced bin, jittered inside it so that the sum never repeats; the
  amplitudes are scaled so that each channel's rms over the band is exactly ``sigma``.
  The derivative is closed-form too (the water's acceleration).
- :class:`WhiteNoise`: unit Gaussian samples on a fixed time grid, drawn in blocks of
  one second from a generator keyed by (seed, tag, block), so a sample depends only on
  the seed and its index.

The two spectra used:

- von Karman (the turbulence; e.g. Simiu & Scanlan, "Wind Effects on Structures"):
  ``S(f) = sigma^2 4 T / (1 + 70.8 (f T)^2)^(5/6)`` with T = L / U the integral time
  scale (L the integral length scale, U the speed that carries the eddies past); it
  integrates to sigma^2 over 0..inf and falls as f^(-5/3) (Kolmogorov's inertial range).
- first-order Gauss-Markov (slowly wandering biases and gains):
  ``S(f) = 4 sigma^2 tau / (1 + (2 pi f tau)^2)``, the spectrum of
  ``dx/dt = -x / tau + white noise``: a random walk that returns to 0 over ~tau.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import numpy as np

Psd = Callable[[np.ndarray], np.ndarray]


def von_karman(time_scale_s: float) -> Psd:
    """The von Karman spectrum with unit variance and integral time scale T (s)."""
    t = float(time_scale_s)
    return lambda f: 4.0 * t / (1.0 + 70.8 * (f * t) ** 2) ** (5.0 / 6.0)


def gauss_markov(tau_s: float) -> Psd:
    """The first-order Gauss-Markov spectrum with unit variance and time constant tau (s)."""
    tau = float(tau_s)
    return lambda f: 4.0 * tau / (1.0 + (2.0 * math.pi * f * tau) ** 2)


class SpectralProcess:
    """Channels of seeded band-limited noise: ``value(t)`` and ``rate(t)`` give one number
    per channel (see the module doc).  ``sigmas[i]`` is channel i's rms (0: silent)."""

    def __init__(
        self,
        rng: np.random.Generator,
        psds: Sequence[Psd],
        sigmas: Sequence[float],
        band_hz: tuple[float, float],
        n: int = 40,
    ) -> None:
        lo, hi = band_hz
        edges = np.geomspace(lo, hi, n + 1)
        rows_w, rows_a, rows_p = [], [], []
        for psd, sigma in zip(psds, sigmas, strict=True):
            f = rng.uniform(edges[:-1], edges[1:])
            power = np.asarray(psd(f), float) * np.diff(edges)
            amp = np.sqrt(2.0 * power)
            total = math.sqrt(float((amp**2).sum()) / 2.0)
            rows_a.append(amp * (float(sigma) / total) if total > 0 else amp * 0.0)
            rows_w.append(2.0 * math.pi * f)
            rows_p.append(rng.uniform(0.0, 2.0 * math.pi, n))
        self.omega = np.array(rows_w)
        self.amp = np.array(rows_a)
        self.phase = np.array(rows_p)
        self.silent = not bool(np.any(self.amp))

    def value(self, t_s: float) -> np.ndarray:
        if self.silent:
            return np.zeros(len(self.amp))
        return (self.amp * np.cos(self.omega * t_s + self.phase)).sum(axis=1)

    def value_and_rate(self, t_s: float) -> tuple[np.ndarray, np.ndarray]:
        """The values and their time derivatives at ``t_s``."""
        if self.silent:
            zero = np.zeros(len(self.amp))
            return zero, zero
        arg = self.omega * t_s + self.phase
        value = (self.amp * np.cos(arg)).sum(axis=1)
        rate = -(self.amp * self.omega * np.sin(arg)).sum(axis=1)
        return value, rate


class WhiteNoise:
    """Unit Gaussian samples, ``channels`` per step of ``step_ns``, keyed by the seed."""

    def __init__(self, seed: int, tag: int, channels: int, step_ns: int) -> None:
        self.seed, self.tag, self.channels = seed, tag, channels
        self.step_ns = int(step_ns)
        self.per_block = max(1, 1_000_000_000 // self.step_ns)
        self._cache: dict[int, np.ndarray] = {}

    def at(self, t_ns: int) -> np.ndarray:
        k = int(t_ns) // self.step_ns
        block, i = divmod(k, self.per_block)
        samples = self._cache.get(block)
        if samples is None:
            if len(self._cache) > 4:
                self._cache.clear()
            rng = np.random.default_rng([self.seed, self.tag, block])
            samples = self._cache[block] = rng.standard_normal((self.per_block, self.channels))
        return samples[i]
