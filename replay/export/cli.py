"""``rovlock export``: recordings to ROS 1 bags or ROS 2 bag folders (see replay/export/bags.py)."""

from __future__ import annotations

import argparse
from pathlib import Path

from replay.errors import ReplayError
from replay.export.targets import (
    EXPORT_TARGETS,
    default_output,
    export_recording,
    help_table,
    target_of,
)

DESCRIPTION = """\
Export recordings to ROS bags with every topic and message and the recorded times.

{targets}

Outputs go beside each recording, or into -o: with one recording PATH, -o is the output
itself; with several or a folder, -o is a folder (created if missing).  An existing output is never
overwritten.  A truncated recording (.mcap.part, or no MCAP footer) is refused: run
'rovlock recover' on it first.  A damaged recording (a chunk whose CRC does not match)
is refused before anything is written (exit 1), unless --salvage: then what is intact
is exported and each damaged part left out is named.
"""


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "export",
        help="export recordings to ROS 1 bags or ROS 2 bag folders",
        description=DESCRIPTION.format(targets=help_table()),
        epilog=(
            "example:\n"
            "  rovlock export recordings/no-disturb-s-csrt.mcap --to rosbag1\n"
            "  rovlock export recordings/*.mcap --to rosbag2 -o bags/\n"
            "  rovlock export recordings/no-disturb-s-csrt.mcap --to rerun -o run.rrd"
        ),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument(
        "paths",
        nargs="+",
        type=Path,
        metavar="PATH",
        help="recordings (.mcap), or folders of them",
    )
    p.add_argument(
        "--to",
        required=True,
        choices=tuple(EXPORT_TARGETS),
        help="the kind of bag (or Rerun recording) to write",
    )
    p.add_argument(
        "-o",
        "--output",
        type=Path,
        metavar="OUT",
        help="output path (one PATH) or output folder (several PATHs)",
    )
    p.add_argument(
        "--salvage",
        action="store_true",
        help="export a damaged recording without its damaged chunks (they are named)",
    )
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    paths = expand(args.paths)
    target = target_of(args.to)
    if target.folder:  # one dataset folder for all of them (tracking sequences)
        return target.load_folder()(args, paths)
    outputs: list[Path] = []
    one_file = len(args.paths) == 1 and not args.paths[0].is_dir()
    if args.output is not None and one_file and not args.output.is_dir():
        outputs = [args.output]
    else:
        folder = args.output
        if folder is not None and not folder.exists():
            try:
                folder.mkdir(parents=True)
            except OSError as exc:
                msg = f"cannot create output folder {folder}: {exc.strerror or exc}"
                raise ReplayError(msg) from None
        outputs = [default_output(p, args.to, folder) for p in paths]
    if len(set(outputs)) != len(outputs):
        msg = "two recordings would export to the same output; export them separately"
        raise ReplayError(msg)
    # refuse before writing anything: a clash found half-way would leave a partial set
    for out in outputs:
        if out.exists() or out.is_symlink():
            msg = f"{out} exists already; it is never overwritten (choose another -o)"
            raise ReplayError(msg)
    for folder in dict.fromkeys(out.parent for out in outputs):
        writable(folder)
    preflight(paths, salvage=args.salvage)
    for path, out in zip(paths, outputs, strict=True):
        try:
            res = export_recording(path, args.to, out, salvage=args.salvage)
        except OSError as exc:  # what the probe could not foresee (e.g. a folder made r/o)
            msg = f"cannot write {out}: {exc.strerror or exc}; nothing of it was kept"
            raise ReplayError(msg) from None
        rate = res.bytes / 1e6 / res.seconds if res.seconds > 0 else float("inf")
        print(
            f"{res.output}  {res.messages} messages on {res.topics} topics, "
            f"{res.bytes / 1e6:.1f} MB in {res.seconds:.2f} s ({rate:.0f} MB/s)"
        )
        for what in res.skipped:
            print(f"  skipped damaged {what}")
    return 0


def writable(folder: Path) -> None:
    """One line (exit 2) when nothing can be created in ``folder`` (a read-only file
    system, no permission): found by creating and removing a probe file there, as the
    export itself would, before any export starts."""
    import os
    import tempfile

    from replay.errors import ReplayError

    try:
        fd, probe = tempfile.mkstemp(prefix=".rovlock-probe-", dir=folder or Path("."))
    except OSError as exc:
        msg = f"cannot write into {folder or Path('.')}: {exc.strerror or exc}; nothing exported"
        raise ReplayError(msg) from None
    os.close(fd)
    os.unlink(probe)


def expand(paths: list[Path]) -> list[Path]:
    """Files as given; a folder gives its ``*.mcap`` files (``.mcap.part`` ones need
    ``rovlock recover`` first and are named in the error if nothing else is there)."""
    from recorder.naming import PART_SUFFIX, SUFFIX

    out: list[Path] = []
    for p in paths:
        if not p.is_dir():
            out.append(p)
            continue
        found = sorted(q for q in p.iterdir() if q.is_file() and q.name.endswith(SUFFIX))
        if not found:
            parts = sorted(q.name for q in p.iterdir() if q.name.endswith(PART_SUFFIX))
            hint = f" (only unfinished {', '.join(parts)}: rovlock recover them)" if parts else ""
            msg = f"{p}: no recordings (*.mcap) in this folder{hint}"
            raise ReplayError(msg)
        out.extend(found)
    return out


def preflight(paths: list[Path], *, salvage: bool = False) -> None:
    """Refuse a truncated, unreadable or (without ``salvage``) damaged recording before
    any output is written."""
    from replay.export.output import check_exportable
    from replay.source import open_log

    for path in paths:
        with open_log(path) as rec:
            check_exportable(rec, path, salvage=salvage)
