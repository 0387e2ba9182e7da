"""`rovlock live`: the terminal UI over the live engine (the built-in simulator by default)."""

from __future__ import annotations

import argparse
from typing import TYPE_CHECKING, Any

from lockctl.cli.session_options import add_session_options, session_config

if TYPE_CHECKING:
    from lockctl.engine import EngineConfig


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
    add_session_options(p)
    p.add_argument(
        "--graphics",
        default="auto",
        choices=("auto", "kitty", "sixel", "halfblock"),
        help="camera picture: auto (ask the terminal; half-blocks in tmux or when "
        "nothing is supported), kitty, sixel or halfblock (default auto)",
    )
    p.set_defaults(func=run)


def build_config(args: argparse.Namespace) -> EngineConfig:
    """The EngineConfig for these arguments (one-line LockctlError on a bad option).

    With a plan in ``--out`` (``rovlock plan init``) the session picks the campaign up:
    it starts on the plan's next cell (its tracker, object and series); a plan that does
    not read, or names a tracker rovlock cannot run, is one line and exit 2."""
    from dataclasses import replace

    from lockctl.cli.plan import open_campaign
    from lockctl.engine.config import validate_config
    from recorder.campaign import campaign_state

    cfg = session_config(args)
    plan = open_campaign(cfg.out_dir)
    if plan is None:
        return cfg
    nxt = campaign_state(cfg.out_dir, plan).next
    if nxt is not None:
        cfg = replace(cfg, disturbance=nxt.disturbance, object=nxt.object, tracker=nxt.tracker)
        validate_config(cfg)
    return cfg


def run(args: argparse.Namespace) -> int:
    from lockctl.tui.app import make_app

    app = make_app(build_config(args), graphics=args.graphics)
    try:
        code = app.run()
    finally:
        # whatever ended the UI (an exception, a signal), neutral first and the file finished
        app.engine.close()
    return int(code or 0)
