"""``rovlock dataset index|check DIR``: publish a folder of recordings (replay/dataset/index.py)."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING

from replay.errors import ReplayError

if TYPE_CHECKING:
    from replay.dataset.croissant import PublishInfo

DESCRIPTION = """\
Prepare a folder of recordings for publishing, and check a published one.

  index DIR   write DIR/manifest.json and DIR/manifest.csv (per recording: file,
              acquisition fields, sha256, bytes, duration, frames, lock segments,
              FAIL and the median position and yaw errors of the live run),
              DIR/croissant.json (MLCommons Croissant 1.0, for dataset hubs and
              mlcroissant), DIR/foxglove-layout.json (camera with the boxes, plots,
              events) and the dataset card DIR/README.md
  check DIR   names follow the scheme, checksums and sizes match the manifest and
              croissant.json, every file opens and is complete, no .part is left,
              schema versions and message types are known, the layout shows every
              camera; lists every problem, exit 1 if any
"""


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "dataset",
        help="index (manifest, datasheet) and check a dataset folder",
        description=DESCRIPTION,
        epilog="example:\n  rovlock dataset index recordings/\n  rovlock dataset check recordings/",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    sub = p.add_subparsers(dest="action", metavar="ACTION", required=True)
    ix = sub.add_parser(
        "index",
        help="write manifest.json, manifest.csv and README.md",
        epilog=(
            "example:\n  rovlock dataset index recordings/ --license CC-BY-4.0 "
            "--creator 'A. Safa' --url https://huggingface.co/datasets/lab/pool-locking"
        ),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    ix.add_argument("dir", type=Path, metavar="DIR")
    ix.add_argument(
        "--force", action="store_true", help="replace a README.md that rovlock did not write"
    )
    pub = ix.add_argument_group("publishing (croissant.json and the dataset card)")
    pub.add_argument("--name", default="", help="dataset name (default: the folder's name)")
    pub.add_argument("--description", default="", help="one paragraph (default: generated)")
    pub.add_argument(
        "--license",
        default="",
        help="SPDX id (CC-BY-4.0, CC0-1.0, ...) or a URL (default: CC-BY-4.0, warned)",
    )
    pub.add_argument(
        "--creator", default="", help="who made it (default: the operators named in the sessions)"
    )
    pub.add_argument("--url", default="", help="the dataset's page (default: a placeholder)")
    pub.add_argument("--version", default="1.0.0", help="dataset version (default: 1.0.0)")
    pub.add_argument("--date-published", default="", metavar="YYYY-MM-DD", help="default: today")
    ck = sub.add_parser(
        "check",
        help="list every problem of a dataset folder (exit 1 if any)",
        epilog="example:\n  rovlock dataset check recordings/",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    ck.add_argument("dir", type=Path, metavar="DIR")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from replay.dataset.croissant import CROISSANT_FILE
    from replay.dataset.foxglove_layout import LAYOUT_FILE
    from replay.dataset.index import (
        DATASHEET,
        MANIFEST_CSV,
        MANIFEST_JSON,
        check_dataset,
        index_dataset,
    )

    if args.action == "index":
        info = publish_info(args)
        manifest = index_dataset(args.dir, force=args.force, info=info)
        rows = manifest["recordings"]
        failed = sum(1 for r in rows if r.get("fail"))
        thrown = sum(1 for r in rows if r.get("discarded"))
        out = f", {thrown} discarded on the verdict card" if thrown else ""
        print(f"indexed {len(rows)} recordings ({failed} FAIL{out}) in {args.dir}")
        for name in (MANIFEST_JSON, MANIFEST_CSV, CROISSANT_FILE, LAYOUT_FILE, DATASHEET):
            print(f"  wrote {args.dir / name}")
        for warning in manifest.get("warnings", []):
            print(f"  warning: {warning}")
        for r in rows:
            for part in str(r.get("note") or "").split("; "):
                if part.startswith("DAMAGED"):
                    print(f"  warning: {r['file']}: {part}")
        for rel in manifest.get("leftovers", []):
            print(f"  warning: {rel} is a leftover .part, not indexed (rovlock dataset check)")
        return 0
    problems, count = check_dataset(args.dir)
    for problem in problems:
        print(f"PROBLEM {problem}")
    for line in plan_completeness(args.dir):
        print(line)
    if problems:
        print(f"{len(problems)} problem(s) in {args.dir} ({count} recordings)")
        return 1
    print(f"ok: {count} recordings in {args.dir}, no problems")
    return 0


def plan_completeness(folder: Path) -> list[str]:
    """With a campaign plan in ``folder``: how complete the dataset is against it (lines
    to print; a campaign not finished is reported, not a problem of the files)."""
    from recorder.campaign import campaign_state
    from recorder.errors import RecorderError
    from recorder.plan import load_plan
    from replay.errors import ReplayError

    try:
        plan = load_plan(folder)
    except RecorderError as exc:
        raise ReplayError(str(exc)) from None
    if plan is None:
        return []
    state = campaign_state(folder, plan)
    doc = state.to_json()
    lines = [
        f"plan: {doc['runs_done']} of {doc['runs_wanted']} planned runs done, "
        f"{sum(1 for c in state.cells if not c.missing)} of {len(state.cells)} cells complete"
    ]
    for c in state.cells:
        bits = [f"{c.missing} missing"] if c.missing else []
        bits += [f"{len(c.of(k))} {k}" for k in ("failed", "discarded") if c.of(k)]
        bits += [f"{len(c.parts)} .part"] if c.parts else []
        if bits:
            lines.append(
                f"  plan: {c.name}: {len(c.of('done'))}/{c.wanted} done, {', '.join(bits)}"
            )
    lines += [f"  plan: {name} is no cell of the plan" for name in state.outside]
    return lines


def publish_info(args: argparse.Namespace) -> PublishInfo:
    """The publisher's choices, checked before anything is written (ReplayError)."""
    import datetime as dt

    from replay.dataset.croissant import PublishInfo

    if args.date_published:
        try:
            dt.date.fromisoformat(args.date_published)
        except ValueError:
            msg = f"--date-published {args.date_published!r} is not a date (YYYY-MM-DD)"
            raise ReplayError(msg) from None
    if args.url and not args.url.startswith(("http://", "https://")):
        msg = f"--url {args.url!r} is not an http(s) URL"
        raise ReplayError(msg)
    return PublishInfo(
        name=args.name,
        description=args.description,
        license=args.license,
        creator=args.creator,
        url=args.url,
        version=args.version,
        date_published=args.date_published,
    )
