"""The simulator's settings: one frozen record, validated once, shared by every part.

Everything the world does is a function of this record and of the thrust it is
given, so two worlds built from equal configs produce the same frames and poses
bit for bit.  Validation raises :class:`LockctlError` with a one-line reason, which
the CLI prints as it is.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

from lockctl import disturbance_schedule as protocol
from lockctl.errors import LockctlError

OBJECTS = ("s", "l")
"""The paper's two targets: ``s`` the MakerBeam structure, ``l`` the ladder on the wall."""

OBJECT_NAMES = {"s": "structure", "l": "ladder"}

DISTURBANCES = ("no", "bubble", "with")
"""The paper's three series: natural drift only; bubbles and a sweeping pole; pushes."""

FRAMES = ("standard", "heavy")
"""BlueROV2 configurations: 6 thrusters (2 vertical) or the Heavy kit with 8 (4 vertical)."""


@dataclass(frozen=True)
class SimConfig:
    """Settings of one simulated session (all SI units, seconds, metres, degrees).

    The defaults are a BlueROV2 with its low-light camera at 640x480 and 30 fps in
    an indoor pool; the disturbance schedule starts ``disturb_start_s`` into the
    run so that a controller has locked before the first push.
    """

    object: str = "s"
    disturbance: str = "no"
    seed: int = 0
    width: int = 640
    height: int = 480
    fps: float = 30.0
    # 200 Hz fixed step: 6-7 physics steps per 30 fps frame, far above the
    # vehicle's fastest time constant (~0.1 s in yaw), cheap in pure Python.
    physics_hz: float = 200.0
    frame: str = "standard"
    # The BlueROV2 low-light HD camera: 80 deg horizontal FOV underwater (datasheet).
    hfov_deg: float = 80.0
    # None: the object's own start depth (structure 1.0 m, ladder 0.5 m), so
    # that the target is framed as the operator would frame it.
    start_depth_m: float | None = None
    # The schedule: the first disturbance starts here; then each push lasts
    # push_duration_s and is followed by push_pause_s of quiet.
    # (the protocol's values: lockctl.disturbance_schedule, also cued to the operator by
    # rovlock live)
    disturb_start_s: float = protocol.DISTURB_START_S
    push_duration_s: float = protocol.PUSH_DURATION_S
    push_pause_s: float = protocol.PUSH_PAUSE_S
    push_distance_m: float = protocol.PUSH_DISTANCE_M
    push_angle_deg: float = protocol.PUSH_ANGLE_DEG
    # A slow, seeded, horizontal water current (pool circulation); its speed
    # wanders between 0.5 and 1.0 times this value.
    current_mps: float = 0.03
    # Net buoyancy, N upwards: Blue Robotics trims the vehicle slightly
    # positive so that it surfaces when unpowered.
    buoyancy_n: float = 0.2
    # Sensor noise, grey levels (1 sigma), and the caustics' strength 0..1.
    noise_sigma: float = 2.5
    caustics: float = 1.0
    # The pool background is ray-cast at this fraction of the frame size and
    # upscaled: water blurs it anyway, and it keeps render() fast.
    background_scale: float = 0.5
    # Natural water movement (docs/sim-world.md "Turbulence"): the rms of the water's
    # turbulent velocity on each axis and the eddies' integral length scale; the yaw
    # part follows from them and the vehicle's length.  0 m/s: none.
    turbulence_mps: float = 0.01
    turbulence_scale_m: float = 0.5
    # The tether: wetted length between the surface and the vehicle (0: no tether) and
    # its diameter (Blue Robotics Fathom ROV tether).
    tether_length_m: float = 5.0
    tether_diameter_m: float = 0.0076
    # The IMU heading as ArduSub's EKF reports it (ATTITUDE): white noise and a slowly
    # wandering bias (1 sigma, Gauss-Markov time constant) on yaw and on yaw rate.
    imu_yaw_noise_deg: float = 0.1
    imu_yaw_bias_deg: float = 1.0
    imu_rate_noise_dps: float = 0.022
    imu_rate_bias_dps: float = 0.01
    imu_bias_tau_s: float = 60.0
    # The camera: exposure time (motion blur from the vehicle's motion during it; 0:
    # no blur) and the slow drift of its auto exposure / gain (1 sigma, time constant).
    exposure_ms: float = 16.0
    gain_drift: float = 0.05
    gain_drift_tau_s: float = 10.0
    # Severity of the bubble, pole and push disturbances in (0, 1]: 1.0 is the paper's
    # protocol; lower means fewer bubbles, a narrower and slower pole sweep, smaller pushes.
    severity: float = 1.0

    def __post_init__(self) -> None:
        if self.object not in OBJECTS:
            msg = f"unknown object {self.object!r}: the simulator has 's' (structure), 'l' (ladder)"
            raise LockctlError(msg)
        if self.disturbance not in DISTURBANCES:
            msg = f"unknown disturbance {self.disturbance!r}: choose one of no, bubble, with"
            raise LockctlError(msg)
        if self.frame not in FRAMES:
            msg = f"unknown frame {self.frame!r}: choose standard or heavy"
            raise LockctlError(msg)
        if not isinstance(self.seed, int) or isinstance(self.seed, bool) or self.seed < 0:
            msg = f"seed must be a non-negative integer, not {self.seed!r}"
            raise LockctlError(msg)
        for name in ("width", "height"):
            value = getattr(self, name)
            if not isinstance(value, int) or not 32 <= value <= 4096:
                msg = f"{name} must be an integer from 32 to 4096, not {value!r}"
                raise LockctlError(msg)
        for f in fields(self):
            value = getattr(self, f.name)
            if isinstance(value, float) and not math.isfinite(value):
                msg = f"{f.name} must be a finite number, not {value!r}"
                raise LockctlError(msg)
        self._check_range("fps", 1.0, 240.0)
        self._check_range("physics_hz", 50.0, 2000.0)
        self._check_range("hfov_deg", 20.0, 150.0)
        if self.start_depth_m is not None:
            self._check_range("start_depth_m", 0.3, 2.0)
        self._check_range("disturb_start_s", 0.0, 3600.0)
        self._check_range("push_duration_s", 0.2, 10.0)
        self._check_range("push_pause_s", 0.0, 60.0)
        self._check_range("push_distance_m", 0.0, 1.0)
        self._check_range("push_angle_deg", 0.0, 90.0)
        self._check_range("current_mps", 0.0, 0.5)
        self._check_range("buoyancy_n", -20.0, 20.0)
        self._check_range("noise_sigma", 0.0, 30.0)
        self._check_range("caustics", 0.0, 2.0)
        self._check_range("background_scale", 0.2, 1.0)
        self._check_range("turbulence_mps", 0.0, 0.2)
        self._check_range("turbulence_scale_m", 0.05, 5.0)
        self._check_range("tether_length_m", 0.0, 100.0)
        self._check_range("tether_diameter_m", 0.001, 0.05)
        for name in ("imu_yaw_noise_deg", "imu_yaw_bias_deg"):
            self._check_range(name, 0.0, 20.0)
        for name in ("imu_rate_noise_dps", "imu_rate_bias_dps"):
            self._check_range(name, 0.0, 5.0)
        self._check_range("imu_bias_tau_s", 1.0, 3600.0)
        self._check_range("exposure_ms", 0.0, 100.0)
        self._check_range("gain_drift", 0.0, 0.5)
        self._check_range("gain_drift_tau_s", 0.5, 600.0)
        if (
            isinstance(self.severity, bool)
            or not isinstance(self.severity, int | float)
            or not (0.0 < self.severity <= 1.0)
        ):
            msg = f"severity must be a number in (0, 1], not {self.severity!r}"
            raise LockctlError(msg)
        if self.physics_hz < self.fps:
            msg = f"physics_hz ({self.physics_hz:g}) must be at least fps ({self.fps:g})"
            raise LockctlError(msg)

    def _check_range(self, name: str, low: float, high: float) -> None:
        value = getattr(self, name)
        if (
            isinstance(value, bool)
            or not isinstance(value, int | float)
            or not (low <= value <= high)
        ):
            msg = f"{name} must be a number from {low:g} to {high:g}, not {value!r}"
            raise LockctlError(msg)

    @property
    def object_name(self) -> str:
        return OBJECT_NAMES[self.object]

    @property
    def physics_step_ns(self) -> int:
        """The fixed integration step in integer nanoseconds."""
        return round(1e9 / self.physics_hz)

    @property
    def frame_period_ns(self) -> int:
        return round(1e9 / self.fps)


def parse_size(text: str) -> tuple[int, int]:
    """Parse ``WxH`` (e.g. ``640x480``); LockctlError with a one-line reason."""
    parts = text.lower().split("x")
    try:
        width, height = (int(p) for p in parts)
    except ValueError:
        msg = f"size {text!r} must be WIDTHxHEIGHT, e.g. 640x480"
        raise LockctlError(msg) from None
    return width, height
