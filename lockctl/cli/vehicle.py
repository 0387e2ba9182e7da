"""``rovlock vehicle``: check a vehicle link before a session, and arm, disarm or set a mode.

Connects as the GCS (sysid 255), waits for the vehicle's heartbeat, watches it for
``--watch`` seconds (heartbeat rate, attitude, depth), reads the FS_* and JS_* parameters,
sets the ``--set`` parameters (each read back), then does what was asked (``--check``: the
preflight checklist, see ``lockctl.link.preflight``; a mode; arm or disarm) and reports the
vehicle's answers.  MANUAL_CONTROL is neutral throughout, and neutral again on exit.
"""

from __future__ import annotations

import argparse
import json
import math
import time
from typing import Any

from lockctl.cli.options import add_signing_key
from lockctl.errors import LockctlError

EPILOG = """example:
  rovlock vehicle --vehicle udpin:0.0.0.0:14550
  rovlock vehicle --vehicle udpin:0.0.0.0:14550 --mode ALT_HOLD --arm --json
  rovlock vehicle --check --set FS_PILOT_TIMEOUT=1.0    # exit 1 when an item fails
"""


def register(subparsers: Any) -> None:
    p = subparsers.add_parser(
        "vehicle",
        help="check the vehicle link; arm, disarm or change mode",
        description=__doc__.split("\n\n")[1] if __doc__ else None,
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument(
        "--vehicle",
        default="udpin:0.0.0.0:14550",
        help="pymavlink URL (default %(default)s, where BlueOS and rovlock sim send)",
    )
    act = p.add_argument_group("actions (at most one of --arm/--disarm, and/or --mode)")
    act.add_argument("--arm", action="store_true", help="arm the vehicle")
    act.add_argument("--disarm", action="store_true", help="disarm the vehicle")
    act.add_argument(
        "--mode",
        default=None,
        help="set the mode: MANUAL, STABILIZE, ALT_HOLD, POSHOLD, ... or a number",
    )
    act.add_argument(
        "--check",
        action="store_true",
        help="the preflight checklist (failsafes, gain, mode, signing, link); "
        "exit 1 on any fail, and --arm is then refused",
    )
    act.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="set an ArduSub parameter (repeatable), checked against ArduSub's "
        "documented range and read back, e.g. FS_PILOT_TIMEOUT=1.0",
    )
    p.add_argument("--timeout", type=float, default=5.0, help="seconds to wait for a heartbeat")
    p.add_argument(
        "--watch",
        type=float,
        default=2.5,
        metavar="S",
        help="seconds to watch the link for its heartbeat rate (default 2.5)",
    )
    add_signing_key(p)
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=run)


def _names(status: Any) -> tuple[str, str]:
    """MAV_TYPE and MAV_AUTOPILOT names without their prefixes, e.g. SUBMARINE, ARDUPILOTMEGA."""
    from lockctl.link.vehicle import mav

    def name(enum: str, value: int) -> str:
        entry = mav.enums.get(enum, {}).get(value)
        return entry.name.removeprefix(enum + "_") if entry is not None else str(value)

    return name("MAV_TYPE", status.vehicle_type), name("MAV_AUTOPILOT", status.autopilot)


def _report(link: Any, asked: dict[str, float]) -> dict[str, Any]:
    st = link.status()
    vtype, autopilot = _names(st)
    params = dict(asked)
    if link.pilot_gain is not None:
        params["JS_GAIN"] = link.pilot_gain
    # ArduSub also broadcasts parameters nobody asked for (STAT_RUNTIME, MIS_TOTAL, ...)
    others = {k: v for k, v in st.params.items() if k not in params}

    def num(v: float) -> float | None:
        return round(v, 4) if math.isfinite(v) else None

    return {
        "url": st.url,
        "sysid": st.sysid,
        "type": vtype,
        "autopilot": autopilot,
        "mode": st.mode,
        "armed": st.armed,
        "yaw_rad": num(st.yaw),
        "yaw_deg": num(math.degrees(st.yaw)) if math.isfinite(st.yaw) else None,
        "depth_m": num(st.depth),
        "heartbeat_hz": round(st.heartbeat_hz, 2),
        "heartbeat_age_s": round(st.heartbeat_age_s, 3),
        "other_gcs": st.other_gcs,
        "params": params,
        "other_params": others,
    }


def run(args: argparse.Namespace) -> int:

    try:
        return _run(args)
    except LockctlError as exc:
        if args.json:  # a script reading stdout gets an answer too (the line goes to stderr)
            print(json.dumps({"url": args.vehicle, "ok": False, "error": str(exc)}))
        raise


def _run(args: argparse.Namespace) -> int:
    from pathlib import Path

    from lockctl.cli.lock import check_seconds
    from lockctl.link import preflight
    from lockctl.link.params import check_value, parse_assignment
    from lockctl.link.vehicle import VehicleLink, mode_number

    if args.arm and args.disarm:
        msg = "--arm and --disarm together: choose one"
        raise LockctlError(msg)
    if args.mode is not None:
        mode_number(args.mode)  # a bad name is refused before connecting, not after
    check_seconds("--timeout", args.timeout)
    check_seconds("--watch", args.watch, zero_ok=True)
    wanted = [parse_assignment(text) for text in args.set]
    for name, value in wanted:
        check_value(name, value)  # refused before anything is sent
    key = Path(args.signing_key) if args.signing_key else None
    link = VehicleLink(args.vehicle, signing_key=key)
    actions: list[dict[str, Any]] = []
    checks: list[Any] | None = None
    try:
        link.open(timeout_s=args.timeout)
        t_end = time.monotonic() + args.watch
        asked = link.read_params(timeout_s=2.0)
        _set_params(link, wanted, actions)
        for name, _ in wanted:  # the values read back after --set
            if (now := link.param_cache.get(name)) is not None:
                asked[name] = now
        while time.monotonic() < t_end:
            time.sleep(0.05)
        if args.mode:
            _act(actions, "mode", lambda: link.set_mode(args.mode))
        if args.check:
            checks = preflight.run(link, signing=key is not None)
        if args.disarm:
            _act(actions, "disarm", link.disarm)
        if args.arm:
            if checks is not None and preflight.worst(checks) == preflight.FAIL:
                actions.append(
                    {
                        "action": "arm",
                        "ok": False,
                        "answer": "refused: " + preflight.summary(checks),
                    }
                )
            else:
                _act(actions, "arm", link.arm)
        want = True if args.arm else False if args.disarm else None
        deadline = time.monotonic() + 2.0  # armed shows in the next heartbeat (1 Hz)
        while want is not None and link.status().armed != want and time.monotonic() < deadline:
            time.sleep(0.05)
        report = _report(link, asked)
    finally:
        link.close()  # neutral first
    report["actions"] = actions
    failed = not all(a["ok"] for a in actions)
    if checks is not None:
        report.update(check=preflight.worst(checks), checks=[c.to_dict() for c in checks])
        failed = failed or preflight.worst(checks) == preflight.FAIL
    _print(report, args.json)
    return 1 if failed else 0


def _set_params(link: Any, wanted: list[tuple[str, float]], actions: list[dict[str, Any]]) -> None:
    """PARAM_SET each; a name the vehicle lacks is bad input (exit 2), a lost answer a fault."""

    for name, _ in wanted:
        if not link.read_params((name,), timeout_s=1.5):
            msg = f"--set {name}: the vehicle has no parameter {name}"
            raise LockctlError(msg)
    for name, value in wanted:
        try:
            got = link.set_param(name, value)
            actions.append(
                {
                    "action": "set",
                    "name": name,
                    "ok": True,
                    "answer": f"{name} = {got:g} (read back)",
                }
            )
        except LockctlError as exc:
            actions.append({"action": "set", "name": name, "ok": False, "answer": str(exc)})


def _act(actions: list[dict[str, Any]], what: str, fn: Any) -> None:

    try:
        fn()
        actions.append({"action": what, "ok": True, "answer": "accepted"})
    except LockctlError as exc:
        actions.append({"action": what, "ok": False, "answer": str(exc)})


def _print(report: dict[str, Any], as_json: bool) -> None:
    if as_json:
        print(json.dumps(report, sort_keys=True))
        return
    for k, v in report.items():
        if k in ("params", "other_params"):
            print(f"{k}:" if v else f"{k}: -")
            for pk, pv in sorted(v.items()):
                print(f"  {pk} = {pv:g}")
        elif k == "actions":
            for a in v:
                print(f"{a['action']}: {'ok' if a['ok'] else 'FAILED'} ({a['answer']})")
        elif k == "checks":
            for c in v:
                value = "-" if c["value"] is None else c["value"]
                print(f"  {c['status'].upper():4s}  {c['name']:18s} {str(value):28s} {c['why']}")
        else:
            print(f"{k}: {v}")
