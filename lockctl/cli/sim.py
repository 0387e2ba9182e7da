"""`rovlock sim`: the simulated BlueROV2 as a standalone vehicle on the network.

It prints the SDP a video receiver needs on stdout (and nothing else there, so
``rovlock sim > sim.sdp`` works); what it is doing goes to stderr: the endpoints at start, then
a status line every few seconds.  Ctrl-C (or SIGTERM) stops it cleanly with exit 0.
"""

from __future__ import annotations

import argparse
import signal
import sys
import threading
import time
from pathlib import Path
from typing import Any

from lockctl.cli.options import add_experiment, add_signing_key
from lockctl.errors import LockctlError

EXAMPLE = """example:
  rovlock sim
  rovlock sim --object l --disturbance with --seed 3 --sdp sim.sdp
  rovlock sim --mavlink udpin:0.0.0.0:14550 --video udp://192.168.2.1:5600 --size 1280x720
  rovlock sim --snapshot start.png --object l --disturbance bubble
  rovlock sim --disturbance bubble --severity 0.25      # fewer bubbles, a narrower sweep

then, from another terminal, e.g.:
  ffplay -protocol_whitelist file,udp,rtp sim.sdp
  mavproxy.py --master udpin:127.0.0.1:14550"""


def register(subparsers: Any) -> None:
    p = subparsers.add_parser(
        "sim",
        help="run the simulated BlueROV2: ArduSub-like MAVLink and an H.264 RTP camera",
        description=(
            "Run a simulated BlueROV2 in a pool, seen from the topside like a BlueOS vehicle: "
            "MAVLink as ArduSub speaks it (heartbeat, attitude, depth, arming, modes, "
            "MANUAL_CONTROL with the joystick gain, the pilot-input failsafe, parameters, "
            "optional signing) and the camera as H.264 RTP (payload 96). The SDP a receiver "
            "needs is printed on stdout; status goes to stderr."
        ),
        epilog=EXAMPLE,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument(
        "--mavlink",
        default="udpout:127.0.0.1:14550",
        metavar="URL",
        help="udpout:HOST:PORT sends to a ground station there (default "
        "%(default)s); udpin:HOST:PORT listens",
    )
    p.add_argument(
        "--video",
        default="udp://127.0.0.1:5600",
        metavar="udp://HOST:PORT",
        help="where the RTP stream goes (default %(default)s)",
    )
    p.add_argument("--no-video", action="store_true", help="MAVLink only, no camera stream")
    add_experiment(p)
    p.add_argument("--seed", type=int, default=0, help="seed of the world (default 0)")
    p.add_argument(
        "--severity",
        type=float,
        default=1.0,
        metavar="S",
        help="severity of the bubbles, pole sweep and pushes, in (0, 1] (default "
        "1.0: the paper's protocol)",
    )
    p.add_argument("--size", default="640x480", metavar="WxH", help="camera size (640x480)")
    p.add_argument("--fps", type=float, default=30.0, help="camera frame rate (default 30)")
    add_signing_key(p, note="; unsigned packets are then refused")
    p.add_argument(
        "--param",
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="set an ArduSub parameter at boot, e.g. FS_PILOT_TIMEOUT=1 (repeatable)",
    )
    p.add_argument("--sdp", type=Path, metavar="FILE", help="also write the SDP to FILE")
    p.add_argument(
        "--snapshot",
        type=Path,
        metavar="FILE.png",
        help="render one frame of the start pose to FILE.png and exit",
    )
    p.add_argument(
        "--at",
        type=float,
        default=0.0,
        metavar="S",
        help="with --snapshot: the frame S seconds in (the vehicle disarmed, so "
        "it drifts with the current and the disturbance)",
    )
    p.add_argument(
        "--duration",
        type=float,
        metavar="S",
        help="stop after S seconds (default: run until Ctrl-C)",
    )
    p.add_argument(
        "--status-every",
        type=float,
        default=5.0,
        metavar="S",
        help="seconds between status lines on stderr, 0 for none (default 5)",
    )
    p.set_defaults(func=run)


def parse_params(items: list[str]) -> dict[str, float]:
    from lockctl.sim.ardusub import PARAM_SPEC

    out: dict[str, float] = {}
    for item in items:
        name, sep, text = item.partition("=")
        name = name.strip().upper()
        try:
            value = float(text)
        except ValueError:
            value = float("nan")
        if not sep or value != value:
            msg = f"--param {item!r}: expected NAME=NUMBER, e.g. FS_PILOT_TIMEOUT=1"
            raise LockctlError(msg)
        if name not in PARAM_SPEC:
            msg = f"--param {name}: the simulator has {', '.join(PARAM_SPEC)}"
            raise LockctlError(msg)
        out[name] = value
    return out


def build_config(args: argparse.Namespace) -> Any:
    from lockctl.sim.config import SimConfig, parse_size

    width, height = parse_size(args.size)
    if width % 2 or height % 2:
        msg = f"size {args.size}: H.264 needs an even width and height"
        raise LockctlError(msg)
    if args.seed < 0:
        msg = f"--seed must be a non-negative integer, not {args.seed}"
        raise LockctlError(msg)
    if not 0.0 < args.severity <= 1.0:  # also catches nan
        msg = f"--severity must be in (0, 1], not {args.severity:g}"
        raise LockctlError(msg)
    return SimConfig(
        object=args.object,
        disturbance=args.disturbance,
        seed=args.seed,
        width=width,
        height=height,
        fps=args.fps,
        severity=args.severity,
    )


def snapshot(config: Any, path: Path, at_s: float = 0.0) -> None:
    import cv2

    from lockctl.sim.physics import NEUTRAL_THRUST
    from lockctl.sim.world import World

    if path.suffix.lower() not in (".png", ".jpg", ".jpeg"):
        msg = f"--snapshot {path}: give a .png (or .jpg) file name"
        raise LockctlError(msg)
    if not 0.0 <= at_s <= 600.0:
        msg = f"--at must be from 0 to 600 seconds, not {at_s:g}"
        raise LockctlError(msg)
    world = World(config)
    world.step(at_s, NEUTRAL_THRUST)  # disarmed: no thrust
    img = world.render()
    try:
        ok = cv2.imwrite(str(path), img)
    except cv2.error:
        ok = False
    if not ok:
        msg = f"cannot write {path} (does the folder exist?)"
        raise LockctlError(msg)


def run(args: argparse.Namespace) -> int:
    config = build_config(args)
    if args.snapshot is not None:
        snapshot(config, args.snapshot, args.at)
        print(
            f"rovlock sim: wrote {args.snapshot} ({config.width}x{config.height})", file=sys.stderr
        )
        return 0
    if args.duration is not None and not args.duration > 0:
        msg = f"--duration must be positive, not {args.duration:g}"
        raise LockctlError(msg)
    params = parse_params(args.param)
    if args.no_video and args.sdp is not None:
        msg = "--sdp with --no-video: there is no stream to describe"
        raise LockctlError(msg)
    from lockctl.sim.mavlink_server import parse_mavlink_url
    from lockctl.sim.rtp import parse_video_url

    parse_mavlink_url(args.mavlink)
    parse_video_url(args.video)  # even with --no-video: a typo is still a typo

    from lockctl.sim.vehicle import SimVehicle

    vehicle = SimVehicle(
        config,
        mavlink=args.mavlink,
        video=None if args.no_video else args.video,
        signing_key=args.signing_key,
        params=params,
    )
    try:
        if vehicle.sdp:
            _write_sdp(vehicle.sdp, args.sdp)
        video = "off" if args.no_video else f"{args.video} (H.264 RTP, payload 96)"
        signing = ", signed" if args.signing_key else ""
        _log(
            f"MAVLink {args.mavlink}{signing}; video {video}, {config.width}x{config.height} "
            f"at {config.fps:g} fps; {config.object_name}, disturbance {config.disturbance}, "
            f"seed {config.seed}, severity {config.severity:g}"
        )
        _serve(vehicle, args.duration, args.status_every)
    finally:
        vehicle.stop()
    if vehicle.error is not None:
        msg = f"the simulator stopped: {type(vehicle.error).__name__}: {vehicle.error}"
        raise LockctlError(msg)
    return 0


def _write_sdp(text: str, path: Path | None) -> None:
    """The file first, then stdout: whoever reads stdout may open the file at once."""
    if path is not None:
        try:
            path.write_text(text)
        except OSError as exc:
            msg = f"cannot write the SDP to {path}: {exc.strerror or exc}"
            raise LockctlError(msg) from None
    sys.stdout.write(text.replace("\r\n", "\n"))
    sys.stdout.flush()


def _log(text: str) -> None:
    print(f"rovlock sim: {text}", file=sys.stderr, flush=True)


def _serve(vehicle: Any, duration: float | None, status_every: float) -> None:
    stop = threading.Event()
    previous = None
    if threading.current_thread() is threading.main_thread():
        previous = signal.signal(signal.SIGTERM, lambda *_: stop.set())
    vehicle.start()
    start = time.monotonic()
    next_status = start + status_every if status_every > 0 else float("inf")
    try:
        while not stop.is_set() and vehicle.error is None:
            now = time.monotonic()
            if duration is not None and now - start >= duration:
                break
            if now >= next_status:
                _log(_status(vehicle))
                next_status += status_every
            stop.wait(0.1)
    except KeyboardInterrupt:
        _log("interrupted, stopping")
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)


def _status(vehicle: Any) -> str:
    import math

    ap, st, truth = vehicle.autopilot, vehicle.stats, vehicle.truth()
    pose = getattr(truth, "pose", truth)
    yaw = math.degrees(getattr(pose, "yaw", 0.0))
    depth = getattr(pose, "z", float("nan"))
    box = getattr(truth, "box", None)
    seen = "target out of view"
    if box is not None:
        seen = f"target {box.x:.0f},{box.y:.0f},{box.w:.0f},{box.h:.0f}"
        seen += "" if getattr(truth, "visible", True) else " (hidden)"
    phase = getattr(truth, "phase", "")
    frames = ""
    if vehicle.streamer is not None:
        skipped = st["frames_skipped"] + st["frames_dropped"]
        frames = f"frames {st['frames_sent']} (skipped {skipped})"
    return (
        f"t={st['time_ns'] / 1e9:7.1f} s  {'ARMED' if ap.armed else 'disarmed'} "
        f"{ap.mode_name:<9} depth {depth:4.2f} m  yaw {yaw:6.1f} deg  "
        f"{seen}  {'push ' + phase + '  ' if phase else ''}"
        f"{frames}"
        f"{'  no pilot input (failsafe)' if ap.failsafe_pilot else ''}"
    )
