"""The vehicle's parameters over MAVLink: which ones rovlock reads, which it may set, how.

Reading: PARAM_REQUEST_READ by name; a vehicle answers within milliseconds and stays silent
on names it does not have.  Setting: PARAM_SET, then the value the vehicle reports back
(its PARAM_VALUE, or a fresh PARAM_REQUEST_READ when that answer was lost) must be the value
asked for; only the parameters of :data:`RANGES` may be set, and only inside the range or
to the values ArduSub documents for them.
"""

from __future__ import annotations

import math
import re
import struct
import threading
import time
from collections.abc import Callable
from typing import Any, NamedTuple, Protocol

from lockctl.errors import LockctlError

#: read back on connect, for the preflight check and the session record (ArduSub names;
#: the ones a vehicle does not have simply stay absent)
PARAM_NAMES = (
    "FS_PILOT_TIMEOUT",
    "FS_PILOT_INPUT",
    "FS_GCS_ENABLE",
    "FS_GCS_TIMEOUT",
    "FS_LEAK_ENABLE",
    "FS_PRESS_ENABLE",
    "FS_TEMP_ENABLE",
    "FS_EKF_ACTION",
    "FS_BATT_ENABLE",
    "FS_TERRAIN_ENAB",
    "FS_CRASH_CHECK",
    "JS_GAIN_DEFAULT",
    "JS_GAIN_MAX",
    "JS_GAIN_MIN",
    "JS_GAIN_STEPS",
    "JS_THR_GAIN",
    "BATT_MONITOR",
    "BATT_FS_LOW_ACT",
    "BATT_FS_CRT_ACT",
    "BATT_LOW_VOLT",
    "BATT_LOW_MAH",
    "SYSID_MYGCS",
    "MAV_GCS_SYSID",
)

MAV_PARAM_TYPE_REAL32 = 9
_SUB = "ArduSub/Parameters.cpp"
_BATT = "libraries/AP_BattMonitor/AP_BattMonitor_Params.cpp, @Values{Sub}"


class Range(NamedTuple):
    """What ArduSub documents for a parameter: a range, or the only values it takes."""

    lo: float
    hi: float
    values: tuple[int, ...] = ()  # an enumeration: only these
    unit: str = ""
    source: str = _SUB

    def allows(self, value: float) -> bool:
        if self.values:
            return value in self.values
        return self.lo <= value <= self.hi

    def describe(self) -> str:
        if self.values:
            return "one of " + ", ".join(str(v) for v in self.values)
        return f"{self.lo:g}..{self.hi:g}{' ' + self.unit if self.unit else ''}"


def _enum(*values: int, source: str = _SUB) -> Range:
    return Range(min(values), max(values), values, source=source)


#: the parameters `rovlock vehicle --set` may change, with ArduSub's documented ranges
#: (ArduPilot master, the @Range / @Values of the file named in `source`)
RANGES: dict[str, Range] = {
    "FS_PILOT_INPUT": _enum(0, 1, 2),  # disabled, warn only, disarm
    "FS_PILOT_TIMEOUT": Range(0.1, 3.0, unit="s"),
    "FS_GCS_ENABLE": _enum(0, 1, 2, 3, 4),  # off, warn, disarm, depth hold, surface
    # ArduSub documents no range (@Units s, @Increment 1): rovlock keeps it to 1..120 s,
    # below 1 s one late 1 Hz GCS heartbeat trips it
    "FS_GCS_TIMEOUT": Range(1.0, 120.0, unit="s", source=_SUB + " (no @Range; rovlock's)"),
    "FS_LEAK_ENABLE": _enum(0, 1, 2),  # off, warn only, surface
    "FS_PRESS_ENABLE": _enum(0, 1),
    "FS_TEMP_ENABLE": _enum(0, 1),
    "FS_EKF_ACTION": _enum(0, 1, 2),
    "FS_CRASH_CHECK": _enum(0, 1, 2),
    "FS_TERRAIN_ENAB": _enum(0, 1, 2),
    "BATT_FS_LOW_ACT": _enum(0, 2, 3, source=_BATT),  # none, disarm, surface
    "BATT_FS_CRT_ACT": _enum(0, 2, 3, source=_BATT),
    "JS_GAIN_DEFAULT": Range(0.1, 1.0),
    "JS_GAIN_MAX": Range(0.2, 1.0),
    "JS_GAIN_MIN": Range(0.1, 0.8),
    "JS_GAIN_STEPS": _enum(*range(1, 11)),
    "JS_THR_GAIN": Range(0.5, 4.0),
}

_ASSIGN = re.compile(r"^\s*([A-Za-z][A-Za-z0-9_]{0,15})\s*=\s*(\S+)\s*$")


def parse_assignment(text: str) -> tuple[str, float]:
    """``NAME=VALUE`` -> (NAME upper-cased, value); a one-line error otherwise."""
    m = _ASSIGN.match(text)
    if m is None:
        msg = f"--set {text!r}: expected NAME=VALUE, e.g. FS_PILOT_TIMEOUT=1.0"
        raise LockctlError(msg)
    name, raw = m.group(1).upper(), m.group(2)
    try:
        value = float(raw)
    except ValueError:
        value = math.nan
    if not math.isfinite(value):
        msg = f"--set {name}: {raw!r} is not a finite number"
        raise LockctlError(msg)
    return name, value


def check_value(name: str, value: float) -> None:
    """Refuse a name rovlock does not set, or a value outside ArduSub's documented range."""
    rng = RANGES.get(name)
    if rng is None:
        msg = (
            f"--set {name}: not a parameter rovlock sets (it sets {', '.join(RANGES)});"
            " use a ground station for others"
        )
        raise LockctlError(msg)
    if not rng.allows(value):
        msg = f"--set {name}={value:g}: outside ArduSub's documented range ({rng.describe()})"
        raise LockctlError(msg)


class ParamCache:
    """Parameter values and types as the vehicle last reported them (thread-safe)."""

    def __init__(self) -> None:
        self.cond = threading.Condition()
        self._values: dict[str, float] = {}
        self._types: dict[str, int] = {}

    def on_value(self, msg: Any) -> None:
        """A PARAM_VALUE from the reader thread."""
        name = msg.param_id if isinstance(msg.param_id, str) else msg.param_id.decode()
        name = name.rstrip("\x00")
        with self.cond:
            self._values[name] = float(msg.param_value)
            self._types[name] = int(msg.param_type)
            self.cond.notify_all()

    def values(self) -> dict[str, float]:
        with self.cond:
            return dict(self._values)

    def get(self, name: str) -> float | None:
        with self.cond:
            return self._values.get(name)

    def type_of(self, name: str) -> int:
        with self.cond:
            return self._types.get(name, MAV_PARAM_TYPE_REAL32)

    def forget(self, name: str) -> None:
        with self.cond:
            self._values.pop(name, None)


class _Link(Protocol):
    """What the functions below need of a :class:`lockctl.link.vehicle.VehicleLink`."""

    param_cache: ParamCache

    @property
    def target(self) -> tuple[int, int]: ...

    def encoder(self) -> Any: ...

    def send_msg(self, msg: Any) -> None: ...


def request(link: _Link, name: str) -> None:
    enc = link.encoder()
    link.send_msg(enc.param_request_read_encode(*link.target, name.encode(), -1))


def read(
    link: _Link,
    names: tuple[str, ...],
    *,
    timeout_s: float,
    settle_s: float,
    monotonic: Callable[[], int] = time.monotonic_ns,
) -> dict[str, float]:
    """Ask for every name not yet known; return what answered within the timeout."""
    cache = link.param_cache
    for name in names:
        if cache.get(name) is None:
            request(link, name)
    # stop once no new answer came for `settle_s` after the first one: a vehicle stays
    # silent on names it does not have, so waiting out the timeout would only cost time
    deadline = monotonic() + int(timeout_s * 1e9)
    seen, quiet_since = -1, monotonic()
    while monotonic() < deadline:
        have = cache.values()
        n = sum(name in have for name in names)
        if n == len(names):
            break
        if n != seen:
            seen, quiet_since = n, monotonic()
        elif n > 0 and monotonic() - quiet_since > settle_s * 1e9:
            break
        time.sleep(0.01)
    have = cache.values()
    return {n: have[n] for n in names if n in have}


def same_float32(a: float, b: float) -> bool:
    """PARAM_VALUE carries a float32: compare at that precision."""
    f32 = struct.unpack("<f", struct.pack("<f", a))[0]
    return math.isclose(f32, b, rel_tol=1e-6, abs_tol=1e-6)


def write(link: _Link, name: str, value: float, *, timeout_s: float = 3.0) -> float:
    """PARAM_SET ``name`` and return the value read back; LockctlError unless it is ``value``."""
    check_value(name, value)
    cache = link.param_cache
    if cache.get(name) is None and not read(link, (name,), timeout_s=1.5, settle_s=0.3):
        msg = f"--set {name}: the vehicle has no parameter {name} (no answer to a read)"
        raise LockctlError(msg)
    cache.forget(name)
    enc = link.encoder()
    link.send_msg(enc.param_set_encode(*link.target, name.encode(), value, cache.type_of(name)))
    got = _wait_value(link, name, timeout_s)
    if got is None:
        msg = f"--set {name}: no PARAM_VALUE from the vehicle within {timeout_s:g} s"
        raise LockctlError(msg)
    if not same_float32(value, got):
        msg = f"--set {name}={value:g}: the vehicle kept {name} = {got:g}"
        raise LockctlError(msg)
    return got


def _wait_value(link: _Link, name: str, timeout_s: float) -> float | None:
    """The answer to PARAM_SET; when it is lost (UDP), ask again by PARAM_REQUEST_READ."""
    cache = link.param_cache
    t_end = time.monotonic() + timeout_s
    next_ask = time.monotonic() + min(0.5, timeout_s / 3)
    with cache.cond:
        while (got := cache._values.get(name)) is None:
            now = time.monotonic()
            if now >= t_end:
                return None
            if now >= next_ask:
                next_ask = now + 0.5
                request(link, name)
            cache.cond.wait(min(t_end, next_ask) - now)
    return got
