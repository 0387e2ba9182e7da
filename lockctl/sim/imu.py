"""The heading and yaw rate as ArduSub reports them: the truth plus the IMU's errors.

ArduSub's ATTITUDE (and the heading its own holds steer by) is the EKF's estimate, which
fuses the gyros with the compass.  What a BlueROV2 reports therefore differs from the
true heading by:

- **a slowly wandering heading bias** (``imu_yaw_bias_deg``, 1 sigma, Gauss-Markov with
  time constant ``imu_bias_tau_s``): the compass's error inside the enclosure (the
  thrusters' and ESCs' currents, the pool's steel), which the EKF follows slowly;
- **heading noise** (``imu_yaw_noise_deg``): what is left of the compass noise after the
  EKF's smoothing;
- **yaw-rate noise** (``imu_rate_noise_dps``): the gyro's white noise through ArduPilot's
  gyro low-pass (INS_GYRO_FILTER, 20 Hz): 4 mdps/sqrt(Hz) (ICM-20602 datasheet,
  DS-000176) x sqrt(pi/2 x 20 Hz) = 0.022 deg/s;
- **a yaw-rate bias** (``imu_rate_bias_dps``, 1 sigma, the same time constant): what the
  boot-time gyro calibration and the EKF's gyro-bias state leave.

Where the figures come from is in docs/sim-world.md.  Noise is sampled every 2.5 ms
(ArduSub's 400 Hz loop) from :class:`~lockctl.sim.signals.WhiteNoise`, the biases are
closed-form band-limited processes, so the readings are a function of the seed and the
time only.  Truth (``World.truth()``, ``/sim/truth``) stays the true heading.
"""

from __future__ import annotations

import math

import numpy as np

from lockctl.sim.config import SimConfig
from lockctl.sim.signals import SpectralProcess, WhiteNoise, gauss_markov

SAMPLE_NS = 2_500_000  # ArduSub's main loop: 400 Hz
BIAS_BAND_HZ = (1e-4, 0.5)
BIAS_SAMPLE_NS = 10_000_000


class Imu:
    """Measured heading and yaw rate from the true ones (see the module doc)."""

    def __init__(self, config: SimConfig) -> None:
        c = config
        self.yaw_noise = math.radians(c.imu_yaw_noise_deg)
        self.rate_noise = math.radians(c.imu_rate_noise_dps)
        rng = np.random.default_rng([c.seed, 0x1A0])
        psd = gauss_markov(c.imu_bias_tau_s)
        self.bias = SpectralProcess(
            rng,
            [psd, psd],
            [math.radians(c.imu_yaw_bias_deg), math.radians(c.imu_rate_bias_dps)],
            BIAS_BAND_HZ,
        )
        self.noise = WhiteNoise(c.seed, 0x1A1, 2, SAMPLE_NS)
        self.off = not (self.yaw_noise or self.rate_noise or not self.bias.silent)
        self._bias_key = -1
        self._bias = np.zeros(2)

    def errors(self, t_ns: int) -> tuple[float, float]:
        """(heading error rad, yaw-rate error rad/s) at ``t_ns``."""
        if self.off:
            return 0.0, 0.0
        key = t_ns // BIAS_SAMPLE_NS  # the biases (<= 0.5 Hz) on a 10 ms grid of time
        if key != self._bias_key:
            self._bias = self.bias.value(key * BIAS_SAMPLE_NS / 1e9)
            self._bias_key = key
        b = self._bias
        n = self.noise.at(t_ns)
        return float(b[0] + self.yaw_noise * n[0]), float(b[1] + self.rate_noise * n[1])

    def read(self, t_ns: int, yaw: float, rate: float) -> tuple[float, float]:
        """The reported (yaw wrapped to [-pi, pi), yaw rate) for the true ones."""
        e_yaw, e_rate = self.errors(t_ns)
        return (yaw + e_yaw + math.pi) % (2.0 * math.pi) - math.pi, rate + e_rate
