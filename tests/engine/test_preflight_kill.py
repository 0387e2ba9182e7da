"""What the preflight check warns about, shown: a locked `rovlock lock` killed with SIGKILL
(no neutral, no close) leaves the simulated ArduSub on its last MANUAL_CONTROL for exactly
the FS_PILOT_TIMEOUT set with `rovlock vehicle --set`, then the pilot-input failsafe
disarms it.  Everything over real UDP on 127.0.0.1; the vehicle is a SimVehicle in this
process, so the test reads the autopilot's own state."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

from lockctl.core.control import NEUTRAL
from lockctl.sim.config import SimConfig
from lockctl.sim.vehicle import SimVehicle
from tests.support.vehicle_cli import ENV, free_udp_port, rovlock
from tests.support.wait import wait_until

TIMEOUT_S = 1.5  # FS_PILOT_TIMEOUT set for the test: neither the default 3 s nor 1 s


def test_sigkill_leaves_the_last_command_for_the_set_timeout(tmp_path: Path) -> None:
    port, vport = free_udp_port(), free_udp_port()
    sim = SimVehicle(
        SimConfig(), mavlink=f"udpout:127.0.0.1:{port}", video=f"udp://127.0.0.1:{vport}"
    )
    ap = sim.autopilot
    with sim:
        sdp = tmp_path / "sim.sdp"
        sdp.write_text(sim.sdp)
        url = f"udpin:127.0.0.1:{port}"
        res = rovlock(
            "vehicle",
            "--vehicle",
            url,
            "--timeout",
            "20",
            "--watch",
            "1.2",
            "--set",
            f"FS_PILOT_TIMEOUT={TIMEOUT_S}",
            "--check",
            "--json",
        )
        assert res.returncode == 0, res.stderr
        checks = {c["name"]: c for c in json.loads(res.stdout)["checks"]}
        assert checks["FS_PILOT_TIMEOUT"]["status"] == "warn"  # 1.5 s > 1.0 s
        assert f"{TIMEOUT_S:g} s" in checks["FS_PILOT_TIMEOUT"]["why"]
        assert ap.params["FS_PILOT_TIMEOUT"] == TIMEOUT_S
        wait_until(lambda: sim.truth().box is not None, 10, "target in view", poll_s=0.005)
        box = ",".join(f"{v:.0f}" for v in sim.truth().box)
        lock = subprocess.Popen(
            [
                sys.executable,
                "-m",
                "lockctl",
                "lock",
                "--vehicle",
                url,
                "--video",
                str(sdp),
                "--roi",
                box,
                "--tracker",
                "kcf",
                "--mode",
                "MANUAL",
                "--arm",
                "--duration",
                "60",
                "--status-every",
                "0",
                "--out",
                str(tmp_path),
            ],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
            env=ENV,
        )
        try:
            assert lock.stdout is not None
            lines = [lock.stdout.readline() for _ in range(2)]
            assert lines[0].startswith("preflight warn: FS_PILOT_TIMEOUT warn"), lines  # 1.5 s
            assert lines[1].startswith("locked on"), (lines, lock.poll() and lock.stderr.read())
            # a thrust command applied by the armed vehicle, then the topside dies
            wait_until(
                lambda: ap.armed and ap.pilot_command != NEUTRAL,
                15,
                "thrust command",
                poll_s=0.005,  # SIGKILL the lock as soon as the vehicle has a thrust command
                state=lambda: (
                    ap.armed,
                    ap.mode_name,
                    ap.pilot_command,
                    ap.failsafe_pilot_ns,
                    ap.last_pilot_ns,
                    sim.clock(),
                    ap.pop_texts(),
                ),
            )
            # killed at once: the lock's commands come and go with the deviation (a still
            # vehicle gets neutral), and the test needs a thrust to be the last one
            lock.send_signal(signal.SIGKILL)
            t_kill = time.monotonic()
            lock.wait(5)
        finally:
            if lock.poll() is None:
                lock.kill()
                lock.wait(5)
        samples = []  # (wall, virtual ns, command, armed) until the failsafe disarmed
        while ap.armed and time.monotonic() - t_kill < TIMEOUT_S + 3:
            samples.append((time.monotonic(), sim.clock(), ap.pilot_command, ap.armed))
            time.sleep(0.005)
        t_disarm = time.monotonic()
        last_cmd_ns, last_cmd, fired_ns = ap.last_pilot_ns, samples[0][2], ap.failsafe_pilot_ns
        assert not ap.armed, "still armed 3 s after the set timeout"
        assert ap.pilot_command == NEUTRAL and ap.failsafe_pilot
    assert last_cmd != NEUTRAL, "the vehicle's last command before the kill was neutral"
    # on the last command, armed, the whole time; measured from the last MANUAL_CONTROL
    # received (the simulator's clock) to the disarm
    assert all(cmd == last_cmd and armed for _, _, cmd, armed in samples)
    assert fired_ns is not None
    held_s = (fired_ns - last_cmd_ns) / 1e9
    print(
        f"held {held_s:.3f} s (simulator clock), kill -> disarm seen {t_disarm - t_kill:.3f} s"
        f" (wall), last command {last_cmd}"
    )
    # the autopilot checks its failsafe every physics step (200 Hz): at most 5 ms late
    assert TIMEOUT_S <= held_s <= TIMEOUT_S + 0.01, held_s
    # and in wall time from the kill: no sooner than the timeout (less the last command's
    # age at the kill), no later than the timeout and a loaded machine's slack
    assert TIMEOUT_S - 0.2 <= t_disarm - t_kill <= TIMEOUT_S + 0.5, t_disarm - t_kill
