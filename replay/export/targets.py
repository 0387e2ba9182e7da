"""The export targets, one registry: ``rovlock export --to NAME`` for each entry.

An export target is a name, the suffix of its output (``NAME.bag``, ``NAME.ros2/``), a
line of help, the pip extra it needs (if any), and its export function, named as
``module:function`` and imported only when that target is used (a target's heavy
dependencies, Rerun's SDK say, are not imported to export a bag).  The CLI's ``--to``
choices, its help table and the default output names are derived from ``EXPORT_TARGETS``.

A new target is one module with its export function (the signature of ``ExportFn``,
returning ``replay.export.output.ExportResult``, written through
``replay.export.output.publish``) plus one entry here; see docs/ARCHITECTURE.md.
"""

from __future__ import annotations

import argparse
import importlib
import os
import textwrap
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Protocol, cast

from recorder.naming import recording_stem
from replay.errors import ReplayError
from replay.export.output import ExportResult


class ExportFn(Protocol):
    def __call__(
        self,
        source: Path,
        target: str,
        out: Path,
        *,
        salvage: bool,
        clock: Callable[[], int],
    ) -> ExportResult: ...


class FolderFn(Protocol):
    """A folder target's command: the parsed ``rovlock export`` options and the
    recordings; the exit status."""

    def __call__(self, args: argparse.Namespace, paths: list[Path]) -> int: ...


@dataclass(frozen=True)
class ExportTarget:
    name: str
    suffix: str  # the output is STEM + suffix, beside the recording or in -o
    help: str  # its line in `rovlock export --help`
    function: str  # "module:function", an ExportFn (a FolderFn for a folder target)
    extra: str = ""  # the pip extra it needs ("rerun": pip install 'rovlock[rerun]')
    #: one dataset folder (-o DIR) for all the recordings given, not an output each
    folder: bool = False

    def _function(self) -> object:
        module, _, attr = self.function.partition(":")
        return getattr(importlib.import_module(module), attr)

    def load(self) -> ExportFn:
        return cast(ExportFn, self._function())

    def load_folder(self) -> FolderFn:
        return cast(FolderFn, self._function())


EXPORT_TARGETS: dict[str, ExportTarget] = {
    t.name: t
    for t in (
        ExportTarget(
            "rosbag1",
            ".bag",
            "ROS 1 bag v2.0, ROS 1 definitions and MD5 sums embedded, the session "
            "metadata as JSON on /rovlock/session (latched)",
            "replay.export.bags:export_bag",
        ),
        ExportTarget(
            "rosbag2",
            ".ros2",
            "ROS 2 bag folder, mcap storage, complete metadata.yaml",
            "replay.export.bags:export_bag",
        ),
        ExportTarget(
            "rosbag2-sqlite3",
            ".ros2-sqlite3",
            "the same with sqlite3 storage (.db3)",
            "replay.export.bags:export_bag",
        ),
        ExportTarget(
            "rerun",
            ".rrd",
            "a Rerun recording, camera (JPEG or H.264) with the reference (red) and tracked "
            "(blue) boxes, deviations, commands, attitude, events and the simulator's truth "
            "as Rerun entities",
            "replay.export.rerun:export_rerun_target",
            extra="rerun",
        ),
        *(
            ExportTarget(
                name,
                "",
                f"-o DIR: {label} tracking dataset, one sequence folder per lock segment "
                "(frames, ground-truth boxes, visibility, meta_info.ini) and DIR/list.txt, "
                "as the tracking toolkits load them (docs/export.md)",
                "replay.export.import_cli:run_export",
                folder=True,
            )
            for name, label in (("got10k", "a GOT-10k"), ("otb", "an OTB"), ("lasot", "a LaSOT"))
        ),
    )
}


def target_of(name: str) -> ExportTarget:
    try:
        return EXPORT_TARGETS[name]
    except KeyError:
        msg = f"unknown target {name!r} (choose from {', '.join(EXPORT_TARGETS)})"
        raise ReplayError(msg) from None


def default_output(source: Path, target: str, out_dir: Path | None = None) -> Path:
    """``STEM`` + the target's suffix (``NAME.bag``, ``NAME.ros2/``, ...), beside the
    source or in ``out_dir``."""
    stem = recording_stem(source.name) or source.name
    return (out_dir or source.parent) / f"{stem}{target_of(target).suffix}"


def export_recording(
    source: str | os.PathLike[str],
    target: str,
    output: str | os.PathLike[str] | None = None,
    *,
    salvage: bool = False,
    clock: Callable[[], int] = time.perf_counter_ns,
) -> ExportResult:
    """Export one recording to ``target`` (a name of ``EXPORT_TARGETS``).  ReplayError on
    bad input; ``DamagedError`` for a damaged recording unless ``salvage``."""
    entry = target_of(target)
    if entry.folder:
        msg = f"--to {target} writes one dataset folder for all the recordings, not a file each"
        raise ReplayError(msg)
    src = Path(source)
    out = Path(output) if output is not None else default_output(src, target)
    return entry.load()(src, target, out, salvage=salvage, clock=clock)


def help_table() -> str:
    """The targets as the help's table: name, output name, what it holds."""
    lines = []
    for t in EXPORT_TARGETS.values():
        extra = f" (needs rovlock[{t.extra}])" if t.extra else ""
        out = "" if t.folder else f"NAME{t.suffix}: "
        text = f"{t.name:<16} {out}{t.help}{extra}"
        lines.append(textwrap.fill(text, 88, initial_indent="  ", subsequent_indent=" " * 19))
    return "\n".join(lines)
