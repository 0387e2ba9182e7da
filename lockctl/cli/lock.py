"""``rovlock lock``: one headless locking session, recorded, with a summary at the end.

Start the engine (the built-in simulator by default, over UDP like a real vehicle), wait
for video, lock on the given box (or the simulator's true target box), hold for
``--duration`` seconds while printing a status line a second, then send neutral, finish
the recording and print a summary (``--json``: one JSON object).  SIGINT, SIGTERM and
SIGHUP end the session the same way: neutral first, then the file finished; the exit
status is then 128 + the signal number.
"""

from __future__ import annotations

import argparse
import json
import math
import signal
import sys
import threading
import time
from typing import TYPE_CHECKING, Any

from lockctl.cli.json_out import stdout_to_stderr
from lockctl.cli.session_options import add_session_options, session_config
from lockctl.errors import LockctlError

if TYPE_CHECKING:
    from lockctl.cli.lock_summary import LockSummary
    from lockctl.engine import Engine, EngineConfig
    from lockctl.geometry import Box

EPILOG = """example:
  rovlock lock --tracker csrt --object s --disturbance with --duration 60 --out recordings
  rovlock lock --vehicle udpin:0.0.0.0:14550 --video rtp://0.0.0.0:5600 --box 300,200,120,90 \\
      --tracker kcf --object l --duration 120 --json
"""


def register(subparsers: Any) -> None:
    # one flat list of options, as --help shows them: longer than 60 lines, read as a table
    p = subparsers.add_parser(
        "lock",
        help="run one headless locking session and record it",
        description=__doc__.split("\n\n")[1] if __doc__ else None,
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    add_session_options(p)
    p.add_argument("--duration", type=float, default=30.0, help="seconds locked (default 30)")
    p.add_argument(
        "--roi",
        "--box",
        dest="roi",
        default=None,
        metavar="x,y,w,h|auto",
        help="the box to lock on, camera pixels; 'auto' (or 'truth'): the "
        "simulator's true target box (the default with the simulator)",
    )
    p.add_argument(
        "--mode",
        default=None,
        help="flight mode to set before locking (default ALT_HOLD with the sim)",
    )
    p.add_argument(
        "--arm",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="arm before locking (default: yes with the sim, no with a vehicle); "
        "refused when the preflight check fails",
    )
    p.add_argument(
        "--stay-armed",
        action="store_true",
        help="leave the vehicle armed at the end (default: a session that armed it "
        "disarms it at its end, neutral first)",
    )
    p.add_argument(
        "--force",
        action="store_true",
        help="arm even when the preflight check fails (see rovlock vehicle --check)",
    )
    p.add_argument(
        "--link-timeout",
        type=float,
        default=5.0,
        metavar="S",
        help="seconds to wait for the vehicle's first heartbeat (default 5)",
    )
    p.add_argument(
        "--status-every",
        type=float,
        default=1.0,
        metavar="S",
        help="seconds between status lines (0: none)",
    )
    p.add_argument("--json", action="store_true", help="print the summary as one JSON object")
    p.set_defaults(func=run)


def _say(text: str, stream: Any) -> None:
    try:
        print(text, file=stream, flush=True)
    except (OSError, ValueError):
        pass  # the terminal went away (SIGHUP over SSH): keep going, the file matters


def _status(engine: Engine, t: float) -> str:
    s = engine.snapshot()
    box = ",".join(f"{v:.0f}" for v in s.box) if s.box else "-"
    dev = s.deviation
    d = f"dX={dev.dx:+.1f} dY={dev.dy:+.1f} dS={dev.ds:+.1f} dYaw={dev.dyaw:+.3f}" if dev else "-"
    c = s.command
    alerts = ",".join(s.alerts) or "-"
    state = "coasting" if s.coasting else str(s.state)  # locked, but neutral (--policy coast)
    return (
        f"t={t:5.1f}s {state:7s} frame={s.frame_seq} fps={s.processed_fps:.0f} "
        f"lat={s.latency_ms:.2f}ms box={box} {d} cmd={c.x},{c.y},{c.z},{c.r} "
        f"rec={s.rec_frames}f/{s.rec_bytes / 1e6:.1f}MB alerts={alerts}"
    )


def check_seconds(option: str, value: float, *, zero_ok: bool = False) -> float:
    """A duration option is a finite number of seconds > 0 (>= 0 with ``zero_ok``):
    refused here, before anything connects, rather than blamed on the vehicle later."""
    if not math.isfinite(value) or value < 0 or (value == 0 and not zero_ok):
        least = ">= 0" if zero_ok else "> 0"
        msg = f"{option} {value:g} must be a number of seconds {least}"
        raise LockctlError(msg)
    return value


def run(args: argparse.Namespace) -> int:
    from lockctl.cli.lock_summary import LockSummary
    from lockctl.cli.lock_summary import result as lock_result
    from lockctl.engine import Engine

    sim = args.vehicle == "sim"
    cfg, box = _config(args, sim)  # every bad option refused before anything connects
    engine = Engine(cfg)
    stop = threading.Event()
    caught: list[int] = []
    locking: list[bool] = []

    def on_signal(signum: int, _frame: Any) -> None:
        caught.append(signum)
        stop.set()
        if locking:  # a plugin tracker being started (spawn, init): stopped at once
            engine.interrupt()

    old = {s: signal.signal(s, on_signal) for s in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)}
    out = sys.stderr if args.json else sys.stdout
    summary = LockSummary()
    engine.on_step = summary.on_step  # the control thread: LockSummary never blocks it
    armed: list[bool] = []  # this session armed the vehicle
    disarm: dict[str, Any] = {}
    try:
        with stdout_to_stderr(args.json):  # a plugin's print must not break the JSON
            try:
                engine.start(link_timeout_s=args.link_timeout)
                armed.append(_prepare(engine, args, sim, out))
                if _wait_for_target(engine, box, stop):
                    locking.append(True)
                    try:
                        _lock(engine, args, box, summary, out)
                    except LockctlError:
                        if not caught:
                            raise
                    finally:
                        locking.clear()
                _hold(engine, args, stop, out)
            finally:
                fault = _vehicle_fault(engine, at_end=True)
                if fault is not None:
                    engine.vehicle_lost(fault)  # the recording says so, before it is closed
                elif any(armed):
                    disarm = _disarm_at_end(engine, args, out)  # neutral first, then disarm
                engine.close()  # neutral first, then the recording finished
                summary.finish()
    finally:
        for s, h in old.items():
            signal.signal(s, h)
    result = lock_result(engine, summary, sim, caught)
    if fault is not None:
        result["vehicle_error"] = fault
    result.update(disarm)
    if args.json:
        _say(json.dumps(result, sort_keys=True), sys.stdout)
    else:
        for k, v in result.items():
            _say(f"{k}: {v}", sys.stdout)
    if engine.recording is not None and engine.recording.final is None:
        return 1  # the recording could not be finished (the reason is in "recording_error")
    if fault is not None:
        return 1  # the vehicle went away (the reason is in "vehicle_error")
    if "disarm_error" in disarm:
        return 1  # the vehicle stayed armed although asked (the reason is in "disarm_error")
    return 128 + caught[0] if caught else 0


def _config(args: argparse.Namespace, sim: bool) -> tuple[EngineConfig, Box | None]:
    """The engine's config and the box to lock on (None: the simulator's true box), or
    LockctlError for the first bad option; the recording folder is created."""
    from lockctl.link.vehicle import mode_number, parse_url

    check_seconds("--duration", args.duration)
    check_seconds("--link-timeout", args.link_timeout)
    check_seconds("--status-every", args.status_every, zero_ok=True)
    if not sim:
        parse_url(args.vehicle)  # a malformed URL is the first thing to say
    if args.mode is not None:
        mode_number(args.mode)  # refused before connecting, not after
    box = _box(args.roi, sim)
    return session_config(args), box


def _box(roi: str | None, sim: bool) -> Box | None:
    """``--roi`` as a Box; None for ``auto``/``truth`` (the simulator's true box)."""
    from lockctl.geometry import Box

    roi = roi or ("auto" if sim else None)
    if roi is None:
        msg = "--roi x,y,w,h is needed with a real vehicle (auto is for the simulator)"
        raise LockctlError(msg)
    if roi in ("auto", "truth"):
        if not sim:
            msg = f"--roi {roi} takes the simulator's true box: it needs --vehicle sim"
            raise LockctlError(msg)
        return None
    try:
        return Box.parse(roi)
    except ValueError as exc:
        raise LockctlError(str(exc)) from None


def _wait_for_target(engine: Engine, box: Box | None, stop: threading.Event) -> bool:
    """Wait (10 s at most) for a camera frame and, without a box, a visible true target;
    False when a signal came first."""
    deadline = time.monotonic() + 10.0
    while engine.latest_frame() is None or (box is None and engine.truth_box() is None):
        if (fault := _vehicle_fault(engine)) is not None:
            raise LockctlError(fault, status=1)
        if stop.is_set():
            return False
        if time.monotonic() > deadline:
            msg = "no camera frame (or no visible target) within 10 s: nothing to lock on"
            raise LockctlError(msg)
        stop.wait(0.05)
    return not stop.is_set()


def _lock(
    engine: Engine, args: argparse.Namespace, box: Box | None, summary: LockSummary, out: Any
) -> None:
    """Lock on the box (or the simulator's true box now), the true pose noted first."""
    from lockctl.engine.simbridge import truth_pose

    target = box if box is not None else engine.truth_box()
    if target is None:
        msg = "the simulator's target left the view before the lock"
        raise LockctlError(msg)
    bridge = engine.sim_truth
    if bridge is not None:
        summary.measure_truth(bridge, truth_pose(bridge.truth_now()))
    engine.start_lock(target)
    rec = engine.recording
    _say(
        f"locked on {','.join(f'{v:.0f}' for v in target)} with {args.tracker}, "
        f"recording {rec.path if rec is not None else '-'}",
        out,
    )


def _hold(engine: Engine, args: argparse.Namespace, stop: threading.Event, out: Any) -> None:
    """``--duration`` seconds (or until a signal, or the vehicle goes), a status line every
    ``--status-every`` seconds."""
    t0 = time.monotonic()
    next_status = t0 + args.status_every if args.status_every > 0 else math.inf
    while not stop.is_set() and time.monotonic() - t0 < args.duration:
        if _vehicle_fault(engine) is not None:
            break  # the engine sent neutral already; holding on for nothing helps no one
        stop.wait(min(0.05, max(0.0, next_status - time.monotonic())))
        if time.monotonic() >= next_status:
            _say(_status(engine, time.monotonic() - t0), out)
            next_status += args.status_every


def _vehicle_fault(engine: Engine, *, at_end: bool = False) -> str | None:
    """Why the vehicle is gone, or None: the simulator's process ended under us, or (at the
    end of the session) the link has no heartbeat; the engine has sent neutral already."""
    sim = engine.sim
    code = sim.ended() if sim is not None else None
    if code is not None:
        how = f"killed by {signal.Signals(-code).name}" if code < 0 else f"exit status {code}"
        return (
            f"the simulator process ended ({how}) during the session: the engine sent "
            "neutral and the lock stopped"
        )
    link = engine.link
    if at_end and link is not None and link.closed is False:
        st = engine.snapshot()
        if not st.link_ok and st.heartbeat_age_s > 0:
            return (
                f"the vehicle link was lost: no heartbeat for {st.heartbeat_age_s:.1f} s "
                "when the session ended (the engine sent neutral)"
            )
    return None


def _disarm_at_end(engine: Engine, args: argparse.Namespace, out: Any) -> dict[str, Any]:
    """The session armed the vehicle: at its end (normal, a signal, an error) neutral first,
    then disarm, unless ``--stay-armed``.  What the summary says of it."""
    if args.stay_armed:
        _say("leaving the vehicle armed (--stay-armed)", out)
        return {"disarmed_at_end": False}
    try:
        engine.end_armed()
    except LockctlError as exc:
        _say(f"warning: the vehicle may still be armed: {exc}", sys.stderr)
        return {"disarmed_at_end": False, "disarm_error": str(exc)}
    return {"disarmed_at_end": True}


def _prepare(engine: Engine, args: argparse.Namespace, sim: bool, out: Any) -> bool:
    """Mode, the preflight check said (after the mode, so it checks that one), then arm;
    whether it armed."""
    from lockctl.link import preflight

    mode = args.mode or ("ALT_HOLD" if sim else None)
    if mode:
        engine.set_mode(mode)
    checks = preflight.checks_of(engine.preflight)
    _say(preflight.summary(checks), out)
    if args.arm if args.arm is not None else sim:
        if preflight.worst(checks) == preflight.FAIL and not args.force:
            msg = f"not arming: {preflight.summary(checks)} (--force arms anyway)"
            raise LockctlError(msg)
        engine.arm()
        return True
    return False
