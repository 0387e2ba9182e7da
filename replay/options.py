"""Command-line options shared by replay's commands, declared once.

``--jobs``, ``--engine`` and ``--scheduler`` say how ``replay.executors.run_jobs`` spreads
the work, for ``rovlock replay`` and ``rovlock bench`` alike.
"""

from __future__ import annotations

import argparse
import copy
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TypeVar

from replay.errors import ReplayError

T = TypeVar("T")


def add_parallel_options(
    parser: argparse.ArgumentParser,
    *,
    jobs_default: int,
    jobs_help: str,
    engine_help: str,
    scheduler_note: str = "",
) -> None:
    """``--jobs``, ``--engine`` and ``--scheduler``: how ``replay.executors.run_jobs`` spreads
    the work, for ``rovlock replay`` and ``rovlock bench`` alike (``check_parallel``)."""
    parser.add_argument("--jobs", type=int, default=jobs_default, metavar="N", help=jobs_help)
    parser.add_argument("--engine", default="local", choices=("local", "dask"), help=engine_help)
    parser.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        help="Dask scheduler address, e.g. tcp://host:8786 (default: a local cluster of "
        f"--jobs workers){scheduler_note}",
    )


def check_parallel(args: argparse.Namespace) -> None:
    """ReplayError for options of ``add_parallel_options`` that cannot work together."""

    if args.jobs < 1:
        msg = f"--jobs must be at least 1, got {args.jobs}"
        raise ReplayError(msg)
    # a Namespace built by a caller (plan() in tests) may leave the Dask options out
    if getattr(args, "scheduler", None) and getattr(args, "engine", "local") != "dask":
        msg = "--scheduler needs --engine dask"
        raise ReplayError(msg)


def sweep(
    args: argparse.Namespace,
    run_one: Callable[[argparse.Namespace], int],
    *,
    option: str,
    attr: str,
    values: Sequence[T],
    folder: Callable[[Path, T], Path],
    say: bool = False,
) -> int:
    """``run_one`` (a command's own run) once per value of a sweep option (``--policies``,
    ``--severities``): ``args`` with the option cleared, ``attr`` set to the value and
    ``--out`` its folder; the worst exit status of the runs."""
    status = 0
    for value in values:
        one = copy.copy(args)
        setattr(one, option, None)
        setattr(one, attr, value)
        one.out = str(folder(Path(args.out), value))
        if say:
            print(f"{attr} {value}: {one.out}/")
        status = max(status, run_one(one))
    return status
