"""``rovlock import``: OTB, GOT-10k and LaSOT sequences as recordings
(replay/export/seq_import.py), and ``rovlock export --to got10k|otb|lasot``'s run
(replay/export/seq_export.py)."""

from __future__ import annotations

import argparse
from pathlib import Path

DESCRIPTION = """\
Import single-object-tracking sequences as rovlock recordings, to replay every tracker
on them (rovlock replay --pace every) scored against their ground truth.

A sequence is a folder of frames and a ground-truth file, one x,y,w,h line a frame:
  otb     SEQ/img/0001.jpg ...  SEQ/groundtruth_rect.txt (commas, tabs or spaces)
  got10k  SEQ/00000001.jpg ...  SEQ/groundtruth.txt, absence.label, cover.label
  lasot   SEQ/img/00000001.jpg  SEQ/groundtruth.txt, full_occlusion.txt, out_of_view.txt
A folder with a list.txt (a dataset) imports every sequence it lists.  NaN or zero-size
rows: the target is not in view.  JPEG and PNG files are stored as they are.

Each recording locks on frame 0's ground-truth box, is stamped at --fps, and carries the
ground truth as /sim/truth; its metadata says where it came from (format, folder, the
ground truth's sha256).  Everything is checked before anything is written: no images, a
ground truth with fewer or more lines than frames, a non-number, a negative size, mixed
image sizes or an unreadable image is one line naming the file (and line), exit 2.
An existing recording is never overwritten.
"""


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "import",
        help="import OTB, GOT-10k or LaSOT tracking sequences as recordings",
        description=DESCRIPTION,
        epilog=(
            "example:\n"
            "  rovlock import UOT100/ArmyDiver1 -o imported/\n"
            "  rovlock replay imported/ --trackers all --pace every --results-format otb\n"
            "  rovlock import GOT-10k/val --format got10k --fps 10 -o imported/"
        ),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("paths", nargs="+", type=Path, metavar="DIR", help="sequence folders")
    p.add_argument(
        "--format",
        default="auto",
        choices=("auto", "otb", "got10k", "lasot"),
        help="the sequences' layout (auto: from the files found) [auto]",
    )
    p.add_argument("--fps", type=float, default=30.0, help="frame rate of the stamps [30]")
    p.add_argument(
        "-o", "--output", type=Path, required=True, metavar="OUT", help="recordings folder"
    )
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from replay.export.seq_import import import_sequences

    for res in import_sequences(args.paths, args.output, fmt=args.format, fps=args.fps):
        seq = res.sequence
        truth = "with ground truth" if res.truth else "first box only, no truth"
        print(
            f"{res.output}  {res.frames} frames of {seq.fmt} {seq.folder} "
            f"({seq.image_fmt}, {seq.size[0]}x{seq.size[1]}, {truth})"
        )
    return 0


def run_export(args: argparse.Namespace, paths: list[Path]) -> int:
    """``rovlock export --to got10k|otb|lasot -o DIR``: one dataset folder."""
    from replay.errors import ReplayError
    from replay.export.seq_export import export_sequences

    if args.output is None:
        msg = f"--to {args.to} writes a dataset folder: give it with -o DIR"
        raise ReplayError(msg)
    for s in export_sequences(paths, args.to, args.output):
        print(f"{s.folder}  {len(s.boxes)} frames of {s.log.name}, {s.size[0]}x{s.size[1]}")
    print(f"{args.output}/list.txt  {args.to} dataset")
    return 0
