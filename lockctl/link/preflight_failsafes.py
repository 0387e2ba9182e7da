"""The preflight's failsafe items, judged together: what a real ArduSub does, and when, if
the topside dies (figures from ArduSub SITL, the project's reference notes; docs/engine.md
lists the thresholds).  Part of :mod:`lockctl.link.preflight_rules`, which runs them."""

from __future__ import annotations

from collections.abc import Mapping

from lockctl.link.preflight_check import FAIL, OK, WARN, Check, _int

#: above this a stale thrust lasts longer than the operator can react to it in a pool
PILOT_TIMEOUT_WARN_S = 1.0
#: below this a short link stall (7 lost repeats of rovlock's 25 Hz MANUAL_CONTROL) disarms
PILOT_TIMEOUT_LOW_S = 0.3
#: below this one or two lost 1 Hz GCS heartbeats trip the GCS failsafe
GCS_TIMEOUT_LOW_S = 2.0
#: ArduSub's FS_GCS_TIMEOUT default
GCS_TIMEOUT_DEFAULT_S = 5.0


def _pilot_input(p: Mapping[str, float]) -> Check:
    v = _int(p.get("FS_PILOT_INPUT"))
    name = "FS_PILOT_INPUT"
    if v is None:
        return Check(name, WARN, None, "not reported: cannot tell what a dead topside leaves on")
    if v == 0:
        after = _gcs_disarm_after(p)
        if after is not None:  # measured on ArduSub SITL: the GCS failsafe disarms at 5.16 s
            return Check(
                name,
                WARN,
                0,
                "pilot-input failsafe off: a dead topside's last thrust stays on until the "
                f"GCS failsafe disarms after {after:g} s (FS_GCS_ENABLE 2)",
            )
        return Check(
            name,
            FAIL,
            0,
            "pilot-input failsafe off and no GCS failsafe that disarms: a killed or hung "
            "topside leaves the last thrust on until someone disarms",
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
    if v in (3, 4) and _int(p.get("FS_PILOT_INPUT")) != 2:
        # measured on ArduSub SITL with FS_PILOT_INPUT 0: FS_GCS_ENABLE 3 switched to depth
        # hold at about 5.5 s and the stale thrust stayed on (still on at 15 s)
        return Check(
            name,
            WARN,
            value,
            f"{act} keeps the last pilot input: without the pilot-input failsafe's disarm "
            "the stale thrust stays on (a backup only where it disarms)",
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


def _gcs_disarm_after(p: Mapping[str, float]) -> float | None:
    """FS_GCS_TIMEOUT when the GCS failsafe disarms (FS_GCS_ENABLE 2), else None."""
    if _int(p.get("FS_GCS_ENABLE")) != 2:
        return None
    return float(p.get("FS_GCS_TIMEOUT", GCS_TIMEOUT_DEFAULT_S))


def topside_loss(p: Mapping[str, float]) -> Check:
    """The failsafes judged together: what the vehicle does, and when, if the topside dies
    (rovlock killed, the tether cut) while a thrust is on.  From ArduSub SITL (the
    project's reference figures): the last command is held for FS_PILOT_TIMEOUT, then
    "Lost manual control" and, with FS_PILOT_INPUT 2, a disarm (2.95 s at 3 s, 0.97 s at
    1 s); with FS_PILOT_INPUT 0 the GCS failsafe is all there is: FS_GCS_ENABLE 2 disarms
    at FS_GCS_TIMEOUT (5.16 s at 5 s), 3 (depth hold) and 4 (surface) keep the stale
    thrust on; FS_PILOT_INPUT 1 sets the sticks neutral at FS_PILOT_TIMEOUT and leaves
    the vehicle armed for the GCS failsafe."""
    name = "topside_loss"
    pilot, t_pilot = _int(p.get("FS_PILOT_INPUT")), p.get("FS_PILOT_TIMEOUT")
    gcs = _int(p.get("FS_GCS_ENABLE"))
    t_gcs = float(p.get("FS_GCS_TIMEOUT", GCS_TIMEOUT_DEFAULT_S))
    if pilot is None or (pilot != 0 and t_pilot is None):
        return Check(name, WARN, None, "FS_PILOT_INPUT/FS_PILOT_TIMEOUT not reported: unknown")
    gcs_act = _GCS_ACTIONS.get(gcs, "unknown") if gcs is not None else "not reported"
    if pilot == 2:
        assert t_pilot is not None
        value = f"thrust held {t_pilot:g} s, then disarm"
        status = OK if t_pilot <= PILOT_TIMEOUT_WARN_S else WARN
        return Check(name, status, value, f"the last command stays {t_pilot:g} s, then disarm")
    if pilot == 1:
        assert t_pilot is not None
        then = (
            f"; disarmed after {t_gcs:g} s (GCS failsafe)"
            if gcs == 2
            else f"; the GCS failsafe: {gcs_act}, armed"
        )
        value = f"thrust held {t_pilot:g} s, then neutral, armed"
        status = WARN
        return Check(
            name, status, value, f"the last command stays {t_pilot:g} s, then neutral{then}"
        )
    if gcs == 2:
        value = f"thrust held {t_gcs:g} s, then disarm (GCS failsafe)"
        return Check(
            name,
            WARN,
            value,
            f"no pilot-input failsafe: the last command stays until the GCS failsafe "
            f"disarms after {t_gcs:g} s",
        )
    return Check(
        name,
        FAIL,
        "thrust held until someone disarms",
        f"no pilot-input failsafe, GCS failsafe {gcs_act}: the last command stays on "
        "(ArduSub SITL: still on at 15 s with depth hold)",
    )
