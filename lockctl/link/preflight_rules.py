"""The preflight checklist's rules: pure, one function per item, each threshold a constant.

:func:`evaluate` turns the vehicle's parameters and what the link measured
(:class:`Measured`) into a list of :class:`Check` (``ok`` / ``warn`` / ``fail``, the
value, a one-line why), in a fixed order.  Why the check exists, and how its inputs are
gathered from a link, is in :mod:`lockctl.link.preflight`; docs/engine.md lists the
thresholds.
"""

from __future__ import annotations

import statistics
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, NamedTuple

OK, WARN, FAIL = "ok", "warn", "fail"
RANK = {OK: 0, WARN: 1, FAIL: 2}

#: above this a stale thrust lasts longer than the operator can react to it in a pool
PILOT_TIMEOUT_WARN_S = 1.0
#: below this a short link stall (7 lost repeats of rovlock's 25 Hz MANUAL_CONTROL) disarms
PILOT_TIMEOUT_LOW_S = 0.3
#: below this one or two lost 1 Hz GCS heartbeats trip the GCS failsafe
GCS_TIMEOUT_LOW_S = 2.0
#: the pilot gain rovlock's default PI gains were tuned at (ArduSub's JS_GAIN_DEFAULT)
JS_GAIN_EXPECTED = 0.5
JS_GAIN_TOLERANCE = 0.01
#: ArduSub sends its HEARTBEAT at 1 Hz: below this heartbeats are being lost
HEARTBEAT_MIN_HZ = 0.8
#: round trip above which commands lag by more than ~1.5 camera frames (30 fps) one way
ROUND_TRIP_WARN_S = 0.1
#: round trip above which commands lag by more than 7 frames: the PI loops would oscillate
ROUND_TRIP_FAIL_S = 0.5
#: rovlock's MAVLink system id; ArduSub takes MANUAL_CONTROL only from its SYSID_MYGCS
ROVLOCK_SYSID = 255

#: modes where ArduSub flies the sticks rovlock sends (MANUAL passes them to the thrusters;
#: the others hold heading and/or depth and take the sticks as rate demands)
PILOT_MODES = ("MANUAL", "STABILIZE", "ALT_HOLD", "POSHOLD")
#: modes that take the sticks in a way rovlock's gains were not made for
ODD_MODES = ("ACRO", "SURFTRAK")


class Check(NamedTuple):
    name: str
    status: str  # ok | warn | fail
    value: Any  # JSON-able: a number, a string, or None when the vehicle did not report it
    why: str

    def to_dict(self) -> dict[str, Any]:
        return {"name": self.name, "status": self.status, "value": self.value, "why": self.why}


@dataclass(frozen=True)
class Measured:
    """What the link saw, beside the parameters."""

    mode: str
    heartbeat_hz: float
    link_ok: bool
    round_trips_s: Sequence[float] = ()
    other_gcs: bool = False
    signing: bool = False  # rovlock signs its messages
    vehicle_signs: bool = False  # the vehicle's heartbeats come signed
    pilot_gain: float | None = None  # ArduSub's live PilotGain, when it sends it


def evaluate(params: Mapping[str, float], m: Measured) -> list[Check]:
    """The checklist, in a fixed order (see the module docstring)."""
    return [
        _pilot_input(params),
        _pilot_timeout(params),
        _gcs_failsafe(params),
        _leak(params),
        _battery(params),
        _js_gain(params, m.pilot_gain),
        _gcs_sysid(params),
        _mode(m.mode),
        _other_gcs(m.other_gcs),
        _signing(m.signing, m.vehicle_signs),
        _heartbeat(m.heartbeat_hz, m.link_ok),
        _round_trip(m.round_trips_s),
    ]


# -- the items ----------------------------------------------------------------------------
def _int(v: float | None) -> int | None:
    """An enumeration parameter as the integer it is (PARAM_VALUE carries floats)."""
    return None if v is None else int(round(v))


def _pilot_input(p: Mapping[str, float]) -> Check:
    v = _int(p.get("FS_PILOT_INPUT"))
    name = "FS_PILOT_INPUT"
    if v is None:
        return Check(name, WARN, None, "not reported: cannot tell what a dead topside leaves on")
    if v == 0:
        return Check(
            name,
            FAIL,
            0,
            "pilot-input failsafe off: a killed or hung topside leaves "
            "the last thrust on until someone disarms",
        )
    if v == 1:
        return Check(
            name,
            WARN,
            1,
            "warn only: sticks go neutral after FS_PILOT_TIMEOUT but the vehicle stays armed",
        )
    return Check(name, OK, v, "disarms when MANUAL_CONTROL stops for FS_PILOT_TIMEOUT")


def _pilot_timeout(p: Mapping[str, float]) -> Check:
    v, action = p.get("FS_PILOT_TIMEOUT"), p.get("FS_PILOT_INPUT")
    name = "FS_PILOT_TIMEOUT"
    if v is None:
        return Check(name, WARN, None, "not reported: how long a stale thrust lasts is unknown")
    then = "disarms" if action == 2 else "goes neutral"
    if action == 0:
        return Check(name, WARN, v, "no effect while FS_PILOT_INPUT is 0")
    if v > PILOT_TIMEOUT_WARN_S:
        why = (
            f"a dead topside leaves the last thrust on for {v:g} s before the vehicle {then}"
            f" (warn above {PILOT_TIMEOUT_WARN_S:g} s)"
        )
        return Check(name, WARN, v, why)
    if v < PILOT_TIMEOUT_LOW_S:
        return Check(
            name,
            WARN,
            v,
            f"under {PILOT_TIMEOUT_LOW_S:g} s a short link stall "
            f"already {'disarms' if action == 2 else 'cuts the thrust'}",
        )
    return Check(name, OK, v, f"a stale thrust lasts at most {v:g} s, then the vehicle {then}")


_GCS_ACTIONS = {0: "off", 1: "warn only", 2: "disarm", 3: "depth hold", 4: "surface"}


def _gcs_failsafe(p: Mapping[str, float]) -> Check:
    v, t = p.get("FS_GCS_ENABLE"), p.get("FS_GCS_TIMEOUT")
    name = "FS_GCS_ENABLE"
    if v is None:
        return Check(name, WARN, None, "not reported: no backup to the pilot-input failsafe known")
    act = _GCS_ACTIONS.get(int(v), str(v))
    value = f"{int(v)} ({act})" + (f", FS_GCS_TIMEOUT {t:g} s" if t is not None else "")
    if v in (0, 1):
        return Check(
            name,
            WARN,
            value,
            f"GCS failsafe {act}: losing the topside's heartbeat does not stop the vehicle",
        )
    if t is not None and t < GCS_TIMEOUT_LOW_S:
        return Check(
            name,
            WARN,
            value,
            f"FS_GCS_TIMEOUT under {GCS_TIMEOUT_LOW_S:g} s: one or "
            "two lost 1 Hz heartbeats trip it",
        )
    after = f" after {t:g} s" if t is not None else ""
    return Check(name, OK, value, f"no topside heartbeat{after}: {act}")


def _leak(p: Mapping[str, float]) -> Check:
    v = _int(p.get("FS_LEAK_ENABLE"))
    name = "FS_LEAK_ENABLE"
    if v is None:
        return Check(name, WARN, None, "not reported: a leak may raise nothing")
    if v == 0:
        return Check(name, WARN, 0, "leak failsafe off: a leak raises no alarm")
    then = " and the vehicle surfaces" if v == 2 else " (warn only)"
    return Check(name, OK, v, f"a leak is announced{then}")


def _battery(p: Mapping[str, float]) -> Check:
    mon = p.get("BATT_MONITOR")
    name = "battery_failsafe"
    if not mon:
        return Check(name, OK, "no battery monitor", "BATT_MONITOR 0 or absent: nothing to check")
    low, crit = p.get("BATT_FS_LOW_ACT", 0), p.get("BATT_FS_CRT_ACT", 0)
    volt, mah = p.get("BATT_LOW_VOLT", 0), p.get("BATT_LOW_MAH", 0)
    value = f"BATT_FS_LOW_ACT {low:g}, BATT_FS_CRT_ACT {crit:g}, BATT_LOW_VOLT {volt:g} V"
    if not low and not crit:
        return Check(
            name,
            WARN,
            value,
            "no action on a low battery: a flat pack ends the lock by a brown-out",
        )
    if not volt and not mah:
        return Check(
            name,
            WARN,
            value,
            "an action but no threshold (BATT_LOW_VOLT and BATT_LOW_MAH 0): it never triggers",
        )
    return Check(name, OK, value, "a low battery disarms or surfaces the vehicle")


def _js_gain(p: Mapping[str, float], live: float | None) -> Check:
    g = live if live is not None else p.get("JS_GAIN_DEFAULT")
    name = "JS_GAIN"
    if g is None:
        return Check(name, WARN, None, "not reported: the scale of every command is unknown")
    src = "PilotGain" if live is not None else "JS_GAIN_DEFAULT"
    if abs(g - JS_GAIN_EXPECTED) > JS_GAIN_TOLERANCE:
        return Check(
            name,
            WARN,
            round(g, 3),
            f"{src} {g:g}: every command is scaled "
            f"{g / JS_GAIN_EXPECTED:.2f}x against the {JS_GAIN_EXPECTED:g} the gains "
            "were tuned at",
        )
    return Check(name, OK, round(g, 3), f"{src} {g:g}, the gain rovlock's PI gains assume")


def _gcs_sysid(p: Mapping[str, float]) -> Check:
    v = p.get("SYSID_MYGCS", p.get("MAV_GCS_SYSID"))
    name = "SYSID_MYGCS"
    if v is None:
        why = f"not reported: the vehicle may ignore sysid {ROVLOCK_SYSID}"
        return Check(name, WARN, None, why)
    if int(v) != ROVLOCK_SYSID:
        return Check(
            name,
            FAIL,
            int(v),
            f"the vehicle takes MANUAL_CONTROL only from sysid "
            f"{int(v)}; rovlock is {ROVLOCK_SYSID}",
        )
    return Check(name, OK, int(v), "the vehicle takes rovlock's MANUAL_CONTROL")


def _mode(mode: str) -> Check:
    if mode in PILOT_MODES:
        how = "to the thrusters" if mode == "MANUAL" else "as demands over its own holds"
        return Check("mode", OK, mode, f"{mode} takes rovlock's commands {how}")
    if mode in ODD_MODES:
        return Check(
            "mode", WARN, mode, f"{mode} takes the sticks in a way the gains were not tuned for"
        )
    return Check("mode", FAIL, mode, f"{mode}: ArduSub ignores or overrides pilot input")


def _other_gcs(seen: bool) -> Check:
    if seen:
        return Check(
            "other_gcs",
            FAIL,
            True,
            "another ground station sends MANUAL_CONTROL: "
            "two pilots' commands interleave at the vehicle",
        )
    return Check("other_gcs", OK, False, "no other MANUAL_CONTROL seen on the link")


def _signing(ours: bool, theirs: bool) -> Check:
    value = "on" if ours and theirs else "rovlock only" if ours else "off"
    if ours and theirs:
        return Check("signing", OK, value, "MAVLink 2 signing: only key holders command it")
    if ours:
        return Check(
            "signing",
            WARN,
            value,
            "rovlock signs but the vehicle's messages come "
            "unsigned: its port may take unsigned commands",
        )
    return Check(
        "signing",
        WARN,
        value,
        "no MAVLink signing: anyone on the tether network can command the vehicle",
    )


def _heartbeat(hz: float, link_ok: bool) -> Check:
    if not link_ok:
        return Check("heartbeat", FAIL, round(hz, 2), "no vehicle heartbeat for 2 s: link down")
    if hz <= 0:
        return Check("heartbeat", WARN, None, "one heartbeat seen: the rate is not measured yet")
    if hz < HEARTBEAT_MIN_HZ:
        return Check(
            "heartbeat",
            WARN,
            round(hz, 2),
            f"{hz:.2f} Hz against ArduSub's 1 Hz: heartbeats are being lost",
        )
    return Check("heartbeat", OK, round(hz, 2), f"{hz:.2f} Hz (ArduSub sends 1 Hz)")


def _round_trip(rtts: Sequence[float]) -> Check:
    if not rtts:
        return Check("round_trip", WARN, None, "no TIMESYNC answer: round trip not measured")
    med = statistics.median(rtts)
    value = round(med * 1000, 2)  # ms
    if med > ROUND_TRIP_FAIL_S:
        return Check(
            "round_trip",
            FAIL,
            value,
            f"{med * 1000:.0f} ms: a command arrives more "
            "than 7 camera frames late; the loops would oscillate",
        )
    if med > ROUND_TRIP_WARN_S:
        return Check(
            "round_trip",
            WARN,
            value,
            f"{med * 1000:.0f} ms: every command lags more than 1.5 camera frames",
        )
    return Check("round_trip", OK, value, f"{med * 1000:.1f} ms median of {len(rtts)} TIMESYNC")
