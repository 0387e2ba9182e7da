"""What every export target shares: the result it returns, and how an output is given its
final name (written under a staging name, published only when complete, never over an
existing file)."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any, NamedTuple

from replay.errors import DamagedError, ReplayError


class ExportResult(NamedTuple):
    source: Path
    target: str
    output: Path
    messages: int
    topics: int
    bytes: int  # size of the output (file, or all files of the folder)
    seconds: float
    skipped: tuple[str, ...] = ()  # damaged parts left out (``salvage=True`` only)


def tree_bytes(path: Path) -> int:
    if path.is_file():
        return path.stat().st_size
    return sum(p.stat().st_size for p in path.rglob("*") if p.is_file())


def refuse_existing(output: Path) -> None:
    if output.exists() or output.is_symlink():
        msg = f"{output} exists already; it is never overwritten (choose another -o)"
        raise ReplayError(msg)


def publish(staging: Path, output: Path) -> None:
    """Give the finished staging its final name, never replacing anything."""
    refuse_existing(output)
    if staging.is_dir():
        os.rename(staging, output)  # a directory rename onto a missing path
        staging.parent.rmdir()
        return
    try:
        os.link(staging, output)  # fails if output appeared meanwhile
    except FileExistsError:
        msg = f"{output} appeared while exporting; it is kept, the export is in {staging}"
        raise ReplayError(msg) from None
    staging.unlink()


def check_exportable(recording: Any, source: Path, *, salvage: bool) -> tuple[str, ...]:
    """A recording every export target takes: ReplayError for a truncated one (an
    unfinished recording: ``rovlock recover`` first), ``check_damage`` for the rest."""
    if recording.truncated:
        msg = (
            f"{source} is truncated (an unfinished recording, no MCAP footer); "
            f"export refuses it: make it whole first with: rovlock recover {source}"
        )
        raise ReplayError(msg)
    return check_damage(recording, source, salvage=salvage)


def check_damage(recording: Any, source: Path, *, salvage: bool) -> tuple[str, ...]:
    """Every chunk's CRC checked before anything is written: ``DamagedError`` for a
    damaged recording, or (``salvage``) the lines saying what will be left out."""
    damage = recording.verify()
    lines = tuple(d.describe(recording.start_ns) for d in damage)
    if damage and not salvage:
        more = f" (+{len(damage) - 1} more)" if len(damage) > 1 else ""
        msg = (
            f"{source} is damaged: {lines[0]}{more}; export refuses it (rovlock info "
            f"{source} lists the damage; --salvage exports what is intact)"
        )
        raise DamagedError(msg)
    return lines
