"""`rovlock trackers`: the seven trackers (OpenCV factories, availability, parameters) and
every plugin tracker found (entry points of the group rovlock.trackers: distribution,
version, whether it loads, and the one-line error when it does not)."""

from __future__ import annotations

import argparse
import json
import sys
from typing import Any


def register(subparsers: Any) -> None:
    p = subparsers.add_parser(
        "trackers",
        help="list the seven trackers and the installed plugin trackers, and whether they load",
        description=(
            "List the seven one-shot trackers of the paper by canonical name, the cv2.legacy "
            "factory behind each, whether this OpenCV build provides it, and its default "
            "parameters (as OpenCV reports them; MOSSE and TLD expose none). Exits 1 when "
            "one is missing (install opencv-contrib-python-headless, not the plain build). "
            "Then every plugin tracker installed (an entry point in the group rovlock.trackers) "
            "with its distribution, version and whether it loads; a plugin that does not load "
            "is listed with its one-line error (exit status unchanged)."
        ),
        epilog="example:\n  rovlock trackers\n  rovlock trackers --json",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--json", action="store_true", help="print a JSON document instead of a table")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    import cv2

    from lockctl.trackers.opencv import tracker_info
    from lockctl.trackers.registry import discover

    infos = tracker_info()
    plugins = discover()
    missing = [i.name for i in infos if not i.available]
    if args.json:
        doc = {
            "opencv": cv2.__version__,
            "trackers": [
                {
                    "name": i.name,
                    "factory": i.factory,
                    "available": i.available,
                    "params": i.params,
                    **({"reason": i.reason} if i.reason else {}),
                }
                for i in infos
            ],
            "plugins": [
                {
                    "name": p.name,
                    "spec": p.name,
                    "entry_point": p.spec,
                    "distribution": p.distribution,
                    "version": p.version,
                    "loads": p.loads,
                    **({"error": p.error} if p.error else {}),
                }
                for p in plugins
            ],
        }
        print(json.dumps(doc, indent=2))
    else:
        print(f"OpenCV {cv2.__version__}")
        width = max(len(i.factory) for i in infos)
        for i in infos:
            state = "available" if i.available else "MISSING"
            print(f"{i.name:<11}{i.factory:<{width + 2}}{state}")
            if i.params:
                text = ", ".join(f"{k}={_fmt(v)}" for k, v in i.params.items())
                print(f"{'':11}params: {text}")
            elif i.available:
                print(f"{'':11}params: (none exposed by OpenCV)")
            if i.reason:
                print(f"{'':11}{i.reason}")
        _print_plugins(plugins)
    if missing:
        print(
            f"rovlock trackers: missing: {', '.join(missing)} "
            "(install opencv-contrib-python-headless, not opencv-python-headless)",
            file=sys.stderr,
        )
        return 1
    return 0


def _print_plugins(plugins: list[Any]) -> None:
    if not plugins:
        print("plugins: none installed (entry point group rovlock.trackers)")
        return
    print("plugins (entry point group rovlock.trackers):")
    for p in plugins:
        state = "loads" if p.loads else "BROKEN"
        print(f"{p.name:<11}{p.distribution or '?'} {p.version}  {p.spec}  {state}")
        if p.error:
            print(f"{'':11}{p.error}")


def _fmt(v: Any) -> str:
    if isinstance(v, float):
        return f"{v:.6g}"
    return str(v)
