"""`--vehicle serial:DEVICE:BAUD` through pymavlink's serial connection (pyserial), over a
pty pair with a MAVLink peer on the other end playing an ArduSub autopilot."""

from __future__ import annotations

import json
import os
import threading
import time
import tty
from collections.abc import Iterator

import pytest

from tests.support.fault_helpers import one_line, rovlock

os.environ.setdefault("MAVLINK20", "1")
from pymavlink.dialects.v20 import ardupilotmega as mav2


class PtyAutopilot:
    """The vehicle end of a pty: heartbeats at 5 Hz as a SUBMARINE in MANUAL, every frame
    it receives parsed and kept as (type, sysid, message)."""

    def __init__(self) -> None:
        self.master, self.slave = os.openpty()
        tty.setraw(self.master)
        tty.setraw(self.slave)
        self.device = os.ttyname(self.slave)
        self.received: list[tuple[str, int, object]] = []
        self._stop = threading.Event()
        outer = self

        class _Out:
            def write(self, data: bytes) -> None:
                os.write(outer.master, data)

        self._mav = mav2.MAVLink(_Out(), srcSystem=1, srcComponent=1)
        self._threads = [threading.Thread(target=f, daemon=True) for f in (self._tx, self._rx)]
        for t in self._threads:
            t.start()

    def _tx(self) -> None:
        while not self._stop.wait(0.2):
            self._mav.heartbeat_send(
                mav2.MAV_TYPE_SUBMARINE,
                mav2.MAV_AUTOPILOT_ARDUPILOTMEGA,
                mav2.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED,
                19,
                mav2.MAV_STATE_STANDBY,
            )

    def _rx(self) -> None:
        import select

        parser = mav2.MAVLink(None)
        while not self._stop.is_set():
            ready, _, _ = select.select([self.master], [], [], 0.1)
            if not ready:
                continue
            try:
                data = os.read(self.master, 4096)
            except OSError:
                return
            for msg in parser.parse_buffer(data) or []:
                self.received.append((msg.get_type(), msg.get_srcSystem(), msg))

    def close(self) -> None:
        self._stop.set()
        for t in self._threads:
            t.join(2)
        os.close(self.master)
        os.close(self.slave)


@pytest.fixture
def autopilot() -> Iterator[PtyAutopilot]:
    ap = PtyAutopilot()
    yield ap
    ap.close()


def test_vehicle_over_a_serial_link(autopilot: PtyAutopilot) -> None:
    url = f"serial:{autopilot.device}:115200"
    res = rovlock("vehicle", "--vehicle", url, "--json", "--watch", "1", "--timeout", "10")
    assert res.returncode == 0, res.stderr
    out = json.loads(res.stdout)
    assert (out["type"], out["autopilot"], out["mode"]) == ("SUBMARINE", "ARDUPILOTMEGA", "MANUAL")
    assert out["heartbeat_hz"] > 2 and out["url"] == url
    time.sleep(0.3)
    kinds = {k for k, sysid, _ in autopilot.received if sysid == 255}
    assert {"HEARTBEAT", "MANUAL_CONTROL"} <= kinds  # rovlock's GCS frames reached the vehicle
    manual = [m for k, _, m in autopilot.received if k == "MANUAL_CONTROL"]
    assert all((m.x, m.y, m.z, m.r) == (0, 0, 500, 0) for m in manual)  # neutral only


def test_a_serial_device_that_does_not_exist_is_one_line() -> None:
    res = rovlock("vehicle", "--vehicle", "serial:/dev/ttyNOPE0:57600", "--timeout", "1")
    one_line(res, 2, "cannot open vehicle link serial:/dev/ttyNOPE0:57600")
