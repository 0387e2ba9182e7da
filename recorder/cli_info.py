"""``rovlock info``: what a recording holds (also a truncated ``.part``)."""

from __future__ import annotations

import argparse
import json
import sys
from typing import Any

EPILOG = """\
example:
  rovlock info recordings/with-disturb-s-csrt.mcap
  rovlock info recordings/no-disturb-l-kcf-r2.mcap.part --json

Shows the acquisition fields (disturbance, object, tracker, repeat) and the session
metadata, the duration, per-topic message counts and rates, the frames recorded and
the frames the tracker processed, gaps in the frame sequence, the lock segments with
their ROI and tracker, the events (track lost, link lost, drops, ...).  A truncated
file (a crash left NAME.mcap.part) is read up to its damage and flagged TRUNCATED.
Every chunk's CRC is checked: a damaged recording is summarised without its damaged
chunks, which are listed (DAMAGED, with their log-time range), and info exits 1."""


def register(subparsers: Any) -> None:
    parser = subparsers.add_parser(
        "info",
        help="summarise a recording: acquisition, topics, frames, lock segments, events",
        description="Summarise a rovlock recording (finished .mcap or truncated .mcap.part).",
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("file", metavar="FILE", help="a recording (.mcap or .mcap.part)")
    parser.add_argument("--json", action="store_true", help="print everything as JSON")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from recorder.inspect import format_text, summarize
    from recorder.read.reader import open_recording

    with open_recording(args.file) as rec:
        summary = summarize(rec)
    if args.json:
        print(json.dumps(summary, indent=2, sort_keys=True, default=str))
    else:
        print(format_text(summary))
    damaged = summary["damaged"]
    if damaged:
        more = f" (+{len(damaged) - 1} more, see above)" if len(damaged) > 1 else ""
        print(
            f"rovlock info: error: {args.file} is damaged: {damaged[0]['text']}{more}",
            file=sys.stderr,
        )
        return 1
    return 0
