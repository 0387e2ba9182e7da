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

from lockctl.link.preflight_check import FAIL, OK, RANK, WARN, Check, _int
from lockctl.link.preflight_failsafes import (
    GCS_TIMEOUT_LOW_S,
    PILOT_TIMEOUT_LOW_S,
    PILOT_TIMEOUT_WARN_S,
    _gcs_failsafe,
    _pilot_input,
    _pilot_timeout,
    topside_loss,
)

__all__ = [
    "FAIL",
    "GCS_TIMEOUT_LOW_S",
    "OK",
    "PILOT_TIMEOUT_LOW_S",
    "PILOT_TIMEOUT_WARN_S",
    "RANK",
    "WARN",
    "Check",
    "Measured",
    "evaluate",
    "gcs_sysid_name",
    "topside_loss",
]

#: the pilot gain rovlock's default PI gains were tuned at (ArduSub's JS_GAIN_DEFAULT)
JS_GAIN_EXPECTED = 0.5
JS_GAIN_TOLERANCE = 0.01
#: ArduSub sends its HEARTBEAT at 1 Hz: below this heartbeats are being lost
HEARTBEAT_MIN_HZ = 0.8
#: round trip above which commands lag by more than ~1.5 camera frames (30 fps) one way
ROUND_TRIP_WARN_S = 0.1
#: round trip above which commands lag by more than 7 frames: the PI loops would oscillate
ROUND_TRIP_FAIL_S = 0.5
#: rovlock's MAVLink system id; ArduSub takes MANUAL_CONTROL only from its GCS sysid
#: (MAV_GCS_SYSID, SYSID_MYGCS on older firmware)
ROVLOCK_SYSID = 255

#: modes where ArduSub flies the sticks rovlock sends (MANUAL passes them to the thrusters;
#: the others hold heading and/or depth and take the sticks as rate demands)
PILOT_MODES = ("MANUAL", "STABILIZE", "ALT_HOLD", "POSHOLD")
#: modes that take the sticks in a way rovlock's gains were not made for
ODD_MODES = ("ACRO", "SURFTRAK")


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
    # RC_CHANNELS checked while rovlock sent neutral, those not centred, the first of them
    sticks: tuple[int, int, str] = (0, 0, "")


def evaluate(params: Mapping[str, float], m: Measured) -> list[Check]:
    """The checklist, in a fixed order (see the module docstring)."""
    return [
        _pilot_input(params),
        _pilot_timeout(params),
        _gcs_failsafe(params),
        topside_loss(params),
        _leak(params),
        _battery(params),
        _js_gain(params, m.pilot_gain),
        _gcs_sysid(params),
        _mode(m.mode),
        _other_gcs(m.other_gcs, m.sticks),
        _signing(m.signing, m.vehicle_signs),
        _heartbeat(m.heartbeat_hz, m.link_ok),
        _round_trip(m.round_trips_s),
    ]


# -- the items ----------------------------------------------------------------------------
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


def gcs_sysid_name(p: Mapping[str, float]) -> str:
    """The vehicle's name for the GCS sysid: MAV_GCS_SYSID (ArduPilot 4.6 on, measured on
    SITL 90700977c5), SYSID_MYGCS before; MAV_GCS_SYSID when it reported neither."""
    return "SYSID_MYGCS" if "SYSID_MYGCS" in p and "MAV_GCS_SYSID" not in p else "MAV_GCS_SYSID"


def _gcs_sysid(p: Mapping[str, float]) -> Check:
    name = gcs_sysid_name(p)
    v = p.get(name)
    if v is None:
        why = (
            f"neither MAV_GCS_SYSID nor SYSID_MYGCS reported: the vehicle may ignore "
            f"sysid {ROVLOCK_SYSID}"
        )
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


def _other_gcs(seen: bool, sticks: tuple[int, int, str] = (0, 0, "")) -> Check:
    """What was and was not seen of another pilot.  rovlock's socket shows another
    station's MANUAL_CONTROL only where a router copies it there (BlueOS); ArduSub obeys
    a pilot on any of its ports and forwards nothing between them, so the vehicle's own
    RC_CHANNELS (lockctl.link.sticks) are the evidence where it sends them."""
    samples, foreign, example = sticks
    if seen:
        return Check(
            "other_gcs",
            FAIL,
            "MANUAL_CONTROL seen",
            "another ground station's MANUAL_CONTROL reaches rovlock's link: "
            "two pilots' commands interleave at the vehicle",
        )
    if foreign:
        return Check(
            "other_gcs",
            FAIL,
            f"sticks off neutral in {foreign} of {samples} RC_CHANNELS",
            f"the vehicle applies {example} while rovlock sends neutral: another pilot "
            "commands it (on another port: its MANUAL_CONTROL never reaches this link)",
        )
    if samples:
        return Check(
            "other_gcs",
            OK,
            f"none in {samples} RC_CHANNELS",
            "no other MANUAL_CONTROL on this link, and the vehicle's sticks (RC_CHANNELS) "
            "followed rovlock's neutral: no other pilot acted while checked",
        )
    return Check(
        "other_gcs",
        WARN,
        "not seen on this link; RC_CHANNELS not sent",
        "no other MANUAL_CONTROL on this link, but a pilot on another port of the "
        "autopilot would not show here and the vehicle sends no RC_CHANNELS to check",
    )


def _signing(ours: bool, theirs: bool) -> Check:
    """ArduSub with a key refuses unsigned packets on its other ports but accepts them on
    its first serial port (MAVLink channel 0, "assumed secure, USB"; measured on SITL: an
    unsigned DO_SET_MODE there was obeyed), the port BlueOS reaches it through."""
    value = "on" if ours and theirs else "rovlock only" if ours else "off"
    if ours and theirs:
        return Check(
            "signing",
            WARN,
            value,
            "MAVLink 2 signing both ways, but ArduSub's first serial port (channel 0, the "
            "usual BlueOS path) still takes unsigned commands",
        )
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
