"""`rovlock live`: the terminal UI over the live engine (the built-in simulator by default)."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any


def register(subparsers: Any) -> None:
    p = subparsers.add_parser(
        "live",
        help="run a locking session in the terminal UI (built-in simulator by default)",
        description=(
            "Open the terminal UI: the camera view with the reference box (red) and the "
            "tracked box (blue), vehicle, lock, deviations and commands, recording. Draw a "
            "box (mouse drag, or c and the arrows), press enter to lock and record, s to "
            "stop, space for the e-stop, ? for every key, q to quit safely. Works over SSH "
            "and in tmux. With no --vehicle it runs the built-in simulator."
        ),
        epilog=(
            "example:\n"
            "  rovlock live\n"
            "  rovlock live --vehicle udpin:0.0.0.0:14550 --video rtp://0.0.0.0:5600 "
            "--out /data/pool --gains gains.json\n"
            "  rovlock live --graphics halfblock   # plain cells even if the terminal has images\n"
            "  rovlock live --vehicle udpin:0.0.0.0:14550 --signing-key key.txt   # signed MAVLink"
        ),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument(
        "--vehicle",
        default="sim",
        metavar="sim|URL",
        help="'sim' (the built-in simulator, default) or a pymavlink URL",
    )
    p.add_argument(
        "--video",
        default=None,
        metavar="URL",
        help="video source (default: the simulator's stream / rtp://0.0.0.0:5600)",
    )
    p.add_argument(
        "--out",
        type=Path,
        default=Path("recordings"),
        metavar="DIR",
        help="folder for the recordings (created if missing; default recordings)",
    )
    p.add_argument(
        "--gains",
        type=Path,
        default=None,
        metavar="FILE",
        help="PI gains JSON (as written by Gains.save); default: built-in gains",
    )
    p.add_argument(
        "--tracker",
        default="csrt",
        help="tracker to start with: a built-in, a plugin's name or module:attribute "
        "(default csrt; the setup screen lists the plugins)",
    )
    p.add_argument(
        "--tracker-param",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="a tracker parameter (repeatable; VALUE as JSON, else a string)",
    )
    p.add_argument("--object", default="s", help="object code: s, l or your own (default s)")
    p.add_argument(
        "--disturbance",
        default="no",
        choices=("no", "bubble", "with"),
        help="disturbance named in the file (and run by the simulator)",
    )
    p.add_argument("--seed", type=int, default=0, help="simulator and tracker seed")
    p.add_argument(
        "--signing-key",
        type=Path,
        default=None,
        metavar="FILE",
        help="MAVLink 2 signing key file (as for rovlock lock and vehicle)",
    )
    p.add_argument(
        "--graphics",
        default="auto",
        choices=("auto", "kitty", "sixel", "halfblock"),
        help="camera picture: auto (ask the terminal; half-blocks in tmux or when "
        "nothing is supported), kitty, sixel or halfblock (default auto)",
    )
    p.set_defaults(func=run)


def build_config(args: argparse.Namespace) -> Any:
    """The EngineConfig for these arguments (LockctlError on a bad gains file or folder)."""
    from lockctl.control import DEFAULT_GAINS, Gains
    from lockctl.engine import EngineConfig
    from lockctl.errors import LockctlError

    gains = Gains.load(args.gains) if args.gains is not None else DEFAULT_GAINS
    key = getattr(args, "signing_key", None)
    if key is not None:
        from lockctl.link import load_signing_key

        load_signing_key(key)  # an unreadable key is one line here, before the UI opens
    out = Path(args.out)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        msg = f"cannot use {out} for recordings: {exc.strerror or exc}"
        raise LockctlError(msg) from None
    from lockctl.tracker_registry import parse_params, tracker_name

    # a module:attribute plugin is imported here and goes on by its name
    tracker = args.tracker if args.tracker == "truth" else tracker_name(args.tracker)
    return EngineConfig(
        vehicle=args.vehicle,
        video=args.video,
        out_dir=out,
        tracker=tracker,
        object=args.object,
        disturbance=args.disturbance,
        gains=gains,
        seed=args.seed,
        signing_key=key,
        tracker_params=parse_params(getattr(args, "tracker_param", None)) or None,
    )


def run(args: argparse.Namespace) -> int:
    from lockctl.tui.app import make_app

    app = make_app(build_config(args), graphics=args.graphics)
    try:
        code = app.run()
    finally:
        # whatever ended the UI (an exception, a signal), neutral first and the file finished
        app.engine.close()
    return int(code or 0)
