"""The command-line options more than one command takes, each declared once.

``rovlock lock``, ``live``, ``vehicle``, ``sim`` and ``bench`` add them through these
functions, so an option has one name, one type and one help text wherever it appears.
"""

from __future__ import annotations

import argparse
from pathlib import Path


def add_signing_key(p: argparse.ArgumentParser, *, note: str = "") -> None:
    """``--signing-key FILE``: the MAVLink 2 key (lockctl.signing reads it)."""
    p.add_argument(
        "--signing-key",
        type=Path,
        default=None,
        metavar="FILE",
        help="MAVLink 2 signing key file (32 bytes, 64 hex digits or a passphrase)" + note,
    )


def add_experiment(p: argparse.ArgumentParser) -> None:
    """``--object`` and ``--disturbance``: the experiment a recording's name gives (and
    that the simulator runs); checked by the command, in one line."""
    p.add_argument(
        "--object",
        default="s",
        help="object code: s (the structure, default), l (the ladder) or a code of yours",
    )
    p.add_argument(
        "--disturbance",
        default="no",
        metavar="no|bubble|with",
        help="the paper's series (the simulator runs it; default no)",
    )


def add_gains(p: argparse.ArgumentParser) -> None:
    """``--gains FILE``: the PI gains (lockctl.core.control.Gains.load)."""
    p.add_argument(
        "--gains",
        type=Path,
        default=None,
        metavar="FILE",
        help="PI gains JSON (as written by Gains.save); default: the built-in gains",
    )
