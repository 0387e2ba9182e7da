"""What the engine changes beyond itself is explicit and undone (lockctl/engine/tuning.py).

The GIL switch interval is held from start to close, on every path, counted across
engines; SCHED_FIFO is an EngineConfig option; MAVLINK20 is set where a link is created,
not when lockctl is imported.
"""

from __future__ import annotations

import os
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import pytest

from lockctl.engine import Engine, EngineConfig
from lockctl.engine.tuning import SWITCH_INTERVAL_S, hold_switch_interval
from lockctl.errors import LockctlError
from tests.support.engine_fakes import free_udp_port

BEFORE = 0.004  # a value no engine sets, so a restore is seen


@pytest.fixture(autouse=True)
def known_interval() -> Iterator[None]:
    old = sys.getswitchinterval()
    sys.setswitchinterval(BEFORE)
    yield
    sys.setswitchinterval(old)


def engine(fake, camera, tmp_path: Path, **kw) -> Engine:
    return Engine(
        EngineConfig(vehicle=fake.url, video=camera.url, out_dir=tmp_path, tracker="kcf", **kw)
    )


def test_holds_are_counted_so_overlapping_engines_restore_only_at_the_last() -> None:
    first = hold_switch_interval(0.001)
    second = hold_switch_interval(0.002)  # never raises what the first lowered
    assert sys.getswitchinterval() == pytest.approx(0.001)
    first()
    first()  # idempotent: does not release the second's hold
    assert sys.getswitchinterval() == pytest.approx(0.001)
    second()
    assert sys.getswitchinterval() == pytest.approx(BEFORE)


def test_start_lowers_the_interval_and_close_restores_it(fake, camera, tmp_path) -> None:
    eng = engine(fake, camera, tmp_path)
    eng.start(link_timeout_s=3)
    try:
        assert sys.getswitchinterval() == pytest.approx(SWITCH_INTERVAL_S)
    finally:
        eng.close()
    assert sys.getswitchinterval() == pytest.approx(BEFORE)


def test_a_start_that_fails_restores_the_interval(camera, tmp_path) -> None:
    cfg = EngineConfig(
        vehicle=f"udpin:127.0.0.1:{free_udp_port()}", video=camera.url, out_dir=tmp_path
    )
    with pytest.raises(LockctlError):
        Engine(cfg).start(link_timeout_s=0.3)  # nobody sends a heartbeat
    assert sys.getswitchinterval() == pytest.approx(BEFORE)


def test_a_close_whose_part_raises_still_restores_the_interval(fake, camera, tmp_path) -> None:
    eng = engine(fake, camera, tmp_path)
    eng.start(link_timeout_s=3)
    assert eng.source is not None
    real_close = eng.source.close

    def broken() -> None:
        real_close()
        msg = "the camera would not close"
        raise OSError(msg)

    eng.source.close = broken  # type: ignore[method-assign]
    with pytest.raises(OSError, match="would not close"):
        eng.close()
    assert sys.getswitchinterval() == pytest.approx(BEFORE)


def test_the_process_settings_can_be_left_alone(fake, camera, tmp_path) -> None:
    eng = engine(fake, camera, tmp_path, switch_interval_s=None, realtime=False)
    with eng:
        assert sys.getswitchinterval() == pytest.approx(BEFORE)
        assert not eng.realtime and eng.core.around_update is None
    assert sys.getswitchinterval() == pytest.approx(BEFORE)


@pytest.mark.parametrize("bad", [0.0, -1.0, float("nan"), 2.0])
def test_a_bad_switch_interval_is_one_line(bad: float, tmp_path) -> None:
    with pytest.raises(LockctlError, match="switch interval"):
        Engine(EngineConfig(out_dir=tmp_path, switch_interval_s=bad))


IMPORTS = """
import os
from pymavlink import mavutil  # without MAVLINK20: pymavlink picks MAVLink 1
assert mavutil.mavlink.WIRE_PROTOCOL_VERSION == "1.0"
import lockctl.cli.main, lockctl.link.vehicle, lockctl.engine, lockctl.cli.lock, lockctl.cli.vehicle
import lockctl.tui.app
assert "MAVLINK20" not in os.environ, "an import set MAVLINK20"
from lockctl.link.base import mav, mavlink2_connection
conn = mavlink2_connection("udpout:127.0.0.1:9")
assert os.environ["MAVLINK20"] == "1"
assert mavutil.mavlink is mav and mav.WIRE_PROTOCOL_VERSION == "2.0"
assert type(conn.mav).__module__ == "pymavlink.dialects.v20.ardupilotmega"
conn.close()
print("ok")
"""


def test_mavlink20_is_set_where_a_link_is_created_not_at_import() -> None:
    env = {k: v for k, v in os.environ.items() if k not in ("MAVLINK20", "MAVLINK_DIALECT")}
    res = subprocess.run(
        [sys.executable, "-c", IMPORTS], capture_output=True, text=True, env=env, timeout=120
    )
    assert res.returncode == 0 and res.stdout.strip() == "ok", res.stderr
