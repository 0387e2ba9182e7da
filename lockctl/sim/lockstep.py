"""Lockstep: the simulated vehicle in process, in virtual time, with no sockets.

``Lockstep(config)`` is a :class:`~lockctl.sim.world.World` driven by an
:class:`~lockctl.sim.ardusub.ArduSub` exactly as the UDP vehicle drives them, but the
clock is the world's: nothing happens between calls, and :meth:`advance` runs the
autopilot and the physics at the fixed ``physics_hz`` for as long as asked, as fast as
the machine can.  For benchmarks and tests: a closed loop renders a frame, runs a
tracker and the controller on it, sends MANUAL_CONTROL, advances one frame period, and
so on; the same seed and the same commands give the same frames and poses.

The autopilot sees MANUAL_CONTROL at the virtual time it is sent, so its pilot-input
failsafe (FS_PILOT_TIMEOUT) acts in virtual time too: keep sending, as the engine does.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from lockctl.errors import LockctlError
from lockctl.sim.ardusub import MODES, ArduSub
from lockctl.sim.config import SimConfig
from lockctl.sim.physics import Thrust
from lockctl.sim.world import Truth, World


class Lockstep:
    """World + ArduSub stepped together in virtual nanoseconds."""

    def __init__(self, config: SimConfig, *, params: Mapping[str, float] | None = None) -> None:
        self.config = config
        self.world = World(config)
        self.autopilot = ArduSub(params, boot_ns=self.world.time_ns)
        self.thrust = Thrust()
        self.texts: list[tuple[int, int, str]] = []  # (time_ns, severity, text)

    @property
    def time_ns(self) -> int:
        return self.world.time_ns

    # -- commands ---------------------------------------------------------------------------
    def arm(self) -> bool:
        ok = self.autopilot.arm(self.world.autopilot_input(), self.time_ns)
        self._collect()
        return ok

    def disarm(self) -> bool:
        ok = self.autopilot.disarm()
        self._collect()
        return ok

    def set_mode(self, name: str | int) -> None:
        """Set a mode by name (MANUAL, STABILIZE, ALT_HOLD, POSHOLD) or ArduSub number."""
        if not self.autopilot.set_mode(name, self.world.autopilot_input()):
            msg = f"unknown mode {name!r}: choose one of {', '.join(MODES)}"
            raise LockctlError(msg)

    def manual_control(
        self, x: int, y: int, z: int, r: int, *, sysid: int = 255, target: int = 1
    ) -> bool:
        """A MANUAL_CONTROL as from the ground station (False when ArduSub ignores it)."""
        return self.autopilot.manual_control(x, y, z, r, self.time_ns, sysid=sysid, target=target)

    def set_disturbance(self, name: str) -> None:
        self.world.set_disturbance(name)

    @property
    def armed(self) -> bool:
        return self.autopilot.armed

    @property
    def mode(self) -> str:
        return self.autopilot.mode_name

    # -- time ---------------------------------------------------------------------------------
    def advance(self, dt_ns: int) -> None:
        """Run the autopilot and the physics for ``dt_ns`` of virtual time."""
        if dt_ns < 0:
            msg = f"cannot advance by a negative time ({dt_ns} ns)"
            raise LockctlError(msg)
        step = self.config.physics_step_ns
        end = self.world.time_ns + int(dt_ns)
        while self.world.time_ns + step <= end:
            self._tick(step)
        if end > self.world.time_ns:  # a remainder shorter than a physics step
            self._tick(end - self.world.time_ns)

    def _tick(self, dt_ns: int) -> None:
        now = self.world.time_ns + dt_ns
        self.thrust = self.autopilot.output(self.world.autopilot_input(), dt_ns / 1e9, now)
        self.world.advance_ns(dt_ns, self.thrust)
        self._collect()

    def _collect(self) -> None:
        for severity, text in self.autopilot.pop_texts():
            self.texts.append((self.time_ns, severity, text))

    # -- outputs ------------------------------------------------------------------------------
    def render(self) -> np.ndarray:
        return self.world.render()

    def truth(self) -> Truth:
        return self.world.truth()

    def attitude(self):
        """The vehicle's attitude now, as the ATTITUDE message would give it."""
        from recorder.records import ImuRecord

        roll, pitch, yaw, p, q, r = self.world.attitude()
        return ImuRecord(self.time_ns, roll, pitch, yaw, p, q, r, self.time_ns // 1_000_000)
