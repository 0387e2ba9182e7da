"""The options of one locking session, declared once for ``rovlock lock`` and ``rovlock
live``, and the ``EngineConfig`` they make.

Both commands run the same engine on the same vehicle, camera, tracker and experiment,
so each option has one name, one default, one help text and one check here; each
command adds only its own (``lock``: duration, box, mode, arming; ``live``: graphics).
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING

from lockctl.cli.options import add_experiment, add_gains, add_signing_key
from lockctl.errors import LockctlError

if TYPE_CHECKING:
    from lockctl.engine import EngineConfig

VIDEO_HELP = (
    "video URL: rtp://HOST:PORT[?latency_ms=50&damage=conceal|drop], an .sdp file, "
    "rtsp://HOST/PATH[?transport=tcp|udp], an H.264 or MJPEG file, or anything OpenCV "
    "opens (default: the simulator's stream, or rtp://0.0.0.0:5600, BlueOS's camera)"
)


def add_session_options(p: argparse.ArgumentParser) -> None:
    """The vehicle, the camera, the tracker, the experiment, the gains and the folder."""
    p.add_argument(
        "--vehicle",
        default="sim",
        metavar="sim|URL",
        help="'sim' (the built-in simulator, default) or a pymavlink URL, e.g. udpin:0.0.0.0:14550",
    )
    p.add_argument("--video", default=None, metavar="URL", help=VIDEO_HELP)
    p.add_argument(
        "--tracker",
        default="csrt",
        help="boosting, mil, medianflow, mosse, tld, kcf, csrt (default), truth (sim "
        "only), a plugin's name or module:attribute (rovlock trackers lists them)",
    )
    p.add_argument(
        "--tracker-param",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="a tracker parameter (repeatable; VALUE as JSON, else a string)",
    )
    p.add_argument(
        "--tracker-deadline",
        type=float,
        default=None,
        metavar="S",
        help="seconds each tracker update may take (default 1); a later one fails the "
        "frame as 'timeout', neutral, and a plugin's worker process is killed",
    )
    add_experiment(p)
    add_gains(p)
    p.add_argument("--seed", type=int, default=0, help="simulator and tracker seed (default 0)")
    p.add_argument(
        "--policy",
        default="stop",
        metavar="stop|coast|trust",
        help="what a failed track check does: stop the lock (default), coast (neutral until "
        "the tracker is good again, 2 s at most), trust (only the tracker's flag and a box "
        "leaving the frame stop it, as the paper's system)",
    )
    p.add_argument(
        "--out",
        type=Path,
        default=Path("recordings"),
        metavar="DIR",
        help="folder for the recordings (created if missing; default recordings)",
    )
    p.add_argument(
        "--work-size",
        default=None,
        metavar="WxH",
        help="the tracker's working size (default: the camera's own)",
    )
    add_signing_key(p)


def session_config(args: argparse.Namespace) -> EngineConfig:
    """The EngineConfig of these options, every one checked (one-line LockctlError for the
    first bad one, before anything connects); the recording folder is created."""
    from lockctl.core.control import DEFAULT_GAINS, Gains
    from lockctl.core.lost_policy import check_policy
    from lockctl.engine import EngineConfig
    from lockctl.engine.config import validate_config
    from lockctl.signing import load_signing_key
    from lockctl.sim.config import parse_size
    from lockctl.trackers.isolation import DEADLINE_S, check_deadline
    from lockctl.trackers.registry import parse_params, tracker_name

    gains = Gains.load(args.gains) if args.gains is not None else DEFAULT_GAINS
    if args.signing_key is not None:
        load_signing_key(args.signing_key)  # an unreadable key is one line here
    work = parse_size(args.work_size) if args.work_size else None
    given = getattr(args, "tracker_deadline", None)
    deadline = check_deadline(given) if given is not None else DEADLINE_S
    # a plugin given as module:attribute is imported here and goes on by its name
    tracker = args.tracker if args.tracker == "truth" else tracker_name(args.tracker)
    cfg = EngineConfig(
        vehicle=args.vehicle,
        video=args.video,
        out_dir=Path(args.out),
        tracker=tracker,
        object=args.object,
        disturbance=args.disturbance,
        gains=gains,
        seed=args.seed,
        work_size=work,
        signing_key=args.signing_key,
        tracker_params=parse_params(args.tracker_param) or None,
        tracker_deadline_s=deadline,
        policy=check_policy(args.policy),
    )
    validate_config(cfg)
    make_folder(cfg.out_dir)
    return cfg


def make_folder(out: Path) -> None:
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        msg = f"cannot create the recording folder {out}: {exc.strerror or exc}"
        raise LockctlError(msg) from None
