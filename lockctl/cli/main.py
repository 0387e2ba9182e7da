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
import contextlib
import importlib
import os
import signal
import sys
from collections.abc import Iterator, Sequence

from lockctl import __version__

#: subcommand name -> module that registers it (order = order in --help)
COMMANDS: dict[str, str] = {
    "trackers": "lockctl.cli.trackers",
    "sim": "lockctl.cli.sim",
    "info": "recorder.cli_info",
    "recover": "recorder.cli_recover",
    "lock": "lockctl.cli.lock",
    "vehicle": "lockctl.cli.vehicle",
    "live": "lockctl.cli.live",
    "plan": "lockctl.cli.plan",
    "export": "replay.export.cli",
    "import": "replay.export.import_cli",
    "dataset": "replay.dataset.cli",
    "replay": "replay.cli",
    "report": "replay.cli",
    "bench": "replay.bench.cli",
}


#: commands that write files and clean up after themselves on SIGINT (KeyboardInterrupt):
#: SIGTERM and SIGHUP get the same clean-up (``lock`` and ``live`` handle signals themselves)
CLEAN_STOP = frozenset({"export", "import", "replay", "report", "dataset", "recover", "bench"})


class Stopped(KeyboardInterrupt):
    """SIGTERM or SIGHUP, raised like SIGINT's KeyboardInterrupt so that every clean-up
    written for Ctrl-C (staging files removed, nothing half-written) runs for them too."""

    def __init__(self, signum: int) -> None:
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


@contextlib.contextmanager
def _stop_signals() -> Iterator[None]:
    stops = (signal.SIGTERM, signal.SIGHUP)

    def stop(signum: int, _frame: object) -> None:
        for s in stops:  # the clean-up runs once, not interrupted by a second signal
            signal.signal(s, signal.SIG_IGN)
        raise Stopped(signum)

    old = {s: signal.signal(s, stop) for s in stops}
    try:
        yield
    finally:
        for s, handler in old.items():
            signal.signal(s, handler)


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
    # imported here, not at the top: main() checks that `recorder` is rovlock's own
    # (lockctl.distribution) before anything imports it
    from recorder.errors import RovlockError

    return (RovlockError,)


def _deepest(parser: argparse.ArgumentParser, args: argparse.Namespace) -> argparse.ArgumentParser:
    """The (sub)parser that parsed the last command word (``rovlock dataset index``: index's)."""
    while True:
        sub = next((a for a in parser._actions if isinstance(a, argparse._SubParsersAction)), None)
        chosen = getattr(args, sub.dest, None) if sub is not None else None
        if sub is None or chosen not in sub.choices:
            return parser
        parser = sub.choices[chosen]


def _parse(parser: argparse.ArgumentParser, argv: Sequence[str] | None) -> argparse.Namespace:
    """Parse; an unknown option is reported with the usage of the subcommand it was given to
    (argparse's own check would print the top-level usage)."""
    args, extra = parser.parse_known_args(argv)
    if extra:
        _deepest(parser, args).error(f"unrecognized arguments: {' '.join(extra)}")
    return args


def _broken_pipe() -> int:
    """The reader of our output went away (``rovlock info F | head -1``): stop quietly with
    the status a Unix tool killed by SIGPIPE has, and keep Python from complaining again
    when it flushes stdout at exit."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError):
        pass
    return 128 + signal.SIGPIPE


def main(argv: Sequence[str] | None = None) -> int:
    from lockctl.distribution import foreign_package

    clash = foreign_package()  # before any subcommand module imports recorder or replay
    if clash is not None:
        print(f"rovlock: {clash}", file=sys.stderr)
        return 2
    try:
        try:
            return _main(argv)
        except SystemExit:  # --help, --version, a usage error: their output may hit a pipe too
            sys.stdout.flush()
            raise
    except BrokenPipeError:
        return _broken_pipe()


def _main(argv: Sequence[str] | None) -> int:
    parser = build_parser()
    args = _parse(parser, argv)
    if not getattr(args, "func", None):
        parser.print_help()
        sys.stdout.flush()
        return 2
    stops = _stop_signals() if args.command in CLEAN_STOP else contextlib.nullcontext()
    try:
        with stops:
            status = int(args.func(args) or 0)
            sys.stdout.flush()  # a closed pipe shows here, not in Python's exit handler
        return status
    except BrokenPipeError:
        raise
    except Stopped as exc:
        print(f"rovlock {args.command}: stopped by {exc}", file=sys.stderr)
        return 128 + exc.signum
    except KeyboardInterrupt:
        print("rovlock: interrupted", file=sys.stderr)
        return 130
    except _known_errors() as exc:
        print(f"rovlock {args.command}: error: {exc}", file=sys.stderr)
        return int(getattr(exc, "status", 2))
    except Exception as exc:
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
