"""The `rovlock` command: a thin dispatcher over subcommand modules.

This is the composition root of the distribution, so it names modules of all
three packages; it imports each one lazily and only to register its parser,
which keeps `rovlock --help` fast and the package dependencies one way
(nothing in lockctl imports replay).

Each subcommand module has ``register(subparsers) -> None``; the parser it
adds sets ``func`` to a callable ``(args) -> int``.  Heavy imports belong
inside that callable, not at module top.
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys
from collections.abc import Sequence

from lockctl import __version__

#: subcommand name -> module that registers it (order = order in --help)
COMMANDS: dict[str, str] = {
    "trackers": "lockctl.cli_trackers",
    "sim": "lockctl.sim.cli",
    "info": "recorder.cli_info",
    "recover": "recorder.cli_recover",
    "lock": "lockctl.cli_lock",
    "vehicle": "lockctl.cli_vehicle",
    "live": "lockctl.tui.cli",
    "export": "replay.cli_export",
    "dataset": "replay.cli_dataset",
    "replay": "replay.cli",
    "report": "replay.cli",
    "bench": "replay.cli_bench",
}


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="rovlock",
        description=(
            "Vision-based position locking for the BlueROV2: run, record, replay and "
            "benchmark the seven OpenCV one-shot trackers of Safa et al."
        ),
        epilog="Run 'rovlock COMMAND --help' for a command's options and an example.",
    )
    parser.add_argument("--version", action="version", version=f"rovlock {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for module in COMMANDS.values():
        importlib.import_module(module).register(sub)
    return parser


def _known_errors() -> tuple[type[BaseException], ...]:
    from lockctl.errors import LockctlError
    from recorder.errors import RecorderError
    from replay.errors import ReplayError

    return (LockctlError, RecorderError, ReplayError)


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    try:
        return int(args.func(args) or 0)
    except KeyboardInterrupt:
        print("rovlock: interrupted", file=sys.stderr)
        return 130
    except _known_errors() as exc:
        print(f"rovlock {args.command}: error: {exc}", file=sys.stderr)
        return int(getattr(exc, "exit_code", 2))  # 1 for a damaged recording
    except Exception as exc:  # noqa: BLE001 - last resort: one line, not a traceback
        if os.environ.get("ROVLOCK_DEBUG"):
            raise
        print(
            f"rovlock {args.command}: internal error: {type(exc).__name__}: {exc} "
            "(set ROVLOCK_DEBUG=1 for the traceback)",
            file=sys.stderr,
        )
        return 3


if __name__ == "__main__":
    sys.exit(main())
