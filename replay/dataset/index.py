"""A published dataset folder that explains and checks itself.

``index_dataset(DIR)`` writes, for the recordings (``*.mcap``) under DIR:

- ``manifest.json`` / ``manifest.csv``: one row per recording (``MANIFEST_COLUMNS``, made by
  ``replay.dataset.row.summarize``): file, acquisition fields, sha256, bytes, duration,
  frames, lock segments and the live run's result: FAIL and the median position and yaw
  errors;
- ``README.md``: the datasheet (``replay.dataset.datasheet``), with the results table.

The live result is judged from what was recorded, with replay's own functions: each lock
segment's ``/lock/track`` boxes go through ``replay.criterion.FailureJudge`` (the live
failure detector with the recorded configuration, the position-error bound, and on
simulator recordings the truth overlap), as ``rovlock replay --pace recorded`` judges a
replayed run; errors are ``replay.metrics.position_error`` of the recorded ``/lock/deviation``
dX, dY and its |dYaw|, medians by ``replay.metrics.nan_stat``.  No tracker is re-run.

``check_dataset(DIR)`` returns every problem found (names break the scheme, checksums or
sizes differ from the manifest, a listed file is missing or an unlisted one is there, a
file does not open or is incomplete, a ``.part`` is left, a schema version or message type
is unknown, a chunk is damaged (its CRC or header), a name says another experiment than
the file's session metadata); ``rovlock dataset check`` prints them and exits 1 if there
is one.  ``index_dataset`` refuses (exit 1, nothing written) a recording whose name says
another experiment than its session metadata (a copy under a false name would be
published as that experiment), and a damaged one (a chunk's CRC or header, the data
section's CRC, a metadata checksum: its frames, counts and results would be wrong), with
the damage named and how to salvage the rest (``rovlock recover``).
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any, NamedTuple

from recorder.errors import RecorderError
from recorder.files import STAGING_SUFFIX
from recorder.naming import PART_SUFFIX, SUFFIX
from replay.dataset.croissant import PublishInfo, check_croissant
from replay.dataset.foxglove_layout import LAYOUT_FILE, check_layout
from replay.dataset.names import (
    DATASHEET,
    DATASHEET_MARK,
    MANIFEST_CSV,
    MANIFEST_JSON,
    MANIFEST_VERSION,
)
from replay.dataset.row import (
    MANIFEST_COLUMNS,
    name_mismatch,
    rel_path,
    sha256_file,
    summarize,
)
from replay.errors import ReplayError
from replay.source import check_utf8_name, shown

#: session-metadata schema versions this rovlock reads (MAJOR.MINOR)
KNOWN_SCHEMA_VERSIONS = ("1.0",)


class Problem(NamedTuple):
    path: str  # relative to the dataset folder
    what: str

    def __str__(self) -> str:
        return f"{self.path}: {self.what}"


def _is_bag_folder(path: Path) -> bool:
    return (path / "metadata.yaml").is_file()


def scan(folder: Path) -> tuple[list[Path], list[Path]]:
    """(recordings ``*.mcap``, leftovers ``*.part``) under ``folder``, sorted.

    ROS 2 bag folders (with a ``metadata.yaml``, e.g. from ``rovlock export``) are exports,
    not recordings: their ``.mcap`` storage files are left out.
    """
    recordings: list[Path] = []
    parts: list[Path] = []
    for root, dirs, files in os.walk(folder):
        here = Path(root)
        for d in list(dirs):
            if d.endswith(STAGING_SUFFIX):
                parts.append(here / d)
                dirs.remove(d)
            elif _is_bag_folder(here / d):
                dirs.remove(d)
        for name in files:
            if name.endswith(STAGING_SUFFIX):
                parts.append(here / name)
            elif name.endswith(SUFFIX):
                recordings.append(here / name)
    return sorted(recordings), sorted(parts)


# -- index ------------------------------------------------------------------------------------
def _clean(value: Any) -> Any:
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, float):
        return round(value, 6)
    return value


def written_by_rovlock(text: str) -> bool:
    """Whether a README.md is a datasheet rovlock wrote (its mark on the first line, or on
    the first line after the dataset card's YAML header)."""
    lines = text.split("\n")
    if lines and lines[0].strip() == "---" and "---" in (x.strip() for x in lines[1:]):
        end = next(i for i, x in enumerate(lines[1:], 1) if x.strip() == "---")
        lines = lines[end + 1 :]
    return bool(lines) and lines[0].strip() == DATASHEET_MARK


def read_manifest(folder: Path) -> dict[str, Any]:
    path = folder / MANIFEST_JSON
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        msg = f"{path} does not exist (run: rovlock dataset index {folder})"
        raise ReplayError(msg) from None
    except (OSError, ValueError) as exc:
        msg = f"{path} cannot be read: {exc}"
        raise ReplayError(msg) from None
    if not isinstance(data, dict) or not isinstance(data.get("recordings"), list):
        msg = f"{path} is not a rovlock manifest (no recordings list)"
        raise ReplayError(msg)
    return data


def index_dataset(
    folder: str | os.PathLike[str], *, force: bool = False, info: PublishInfo | None = None
) -> dict[str, Any]:
    """Write manifest.json, manifest.csv, croissant.json, foxglove-layout.json and README.md;
    return the manifest (``warnings``: publishing choices left at a placeholder)."""
    from lockctl import __version__
    from recorder.files import StagedFiles
    from recorder.typestore import SCHEMA_VERSION
    from replay.criterion import FailCriterion
    from replay.dataset.croissant import CROISSANT_FILE, build_croissant
    from replay.dataset.datasheet import render
    from replay.dataset.foxglove_layout import LAYOUT_FILE, build_layout

    folder = Path(folder)
    if not folder.is_dir():
        msg = f"{folder} is not a folder"
        raise ReplayError(msg)
    readme = folder / DATASHEET
    if readme.exists() and not force:
        if not written_by_rovlock(readme.read_text(encoding="utf-8", errors="replace")):
            msg = f"{readme} was not written by rovlock; keep it with another name or use --force"
            raise ReplayError(msg)
    recordings, parts = scan(folder)
    if not recordings:
        msg = f"{folder}: no recordings (*.mcap) to index"
        raise ReplayError(msg)
    check_utf8_name(folder.resolve().name, "the dataset folder")  # the manifest names it
    for p in recordings:  # before anything is read or written
        check_utf8_name(rel_path(folder, p), f"{shown(folder)}: the recording")
    rows = [{k: _clean(v) for k, v in summarize(folder, p).items()} for p in recordings]
    manifest = {
        "manifest_version": MANIFEST_VERSION,
        "dataset": folder.resolve().name,
        "generated_by": f"rovlock {__version__}",
        "schema_version": SCHEMA_VERSION,
        "failure_criterion": FailCriterion().to_dict(),
        "recordings": rows,
    }
    # every file staged first and renamed in at the end: a disk full half-way leaves the
    # earlier index as it was and no temporary behind
    with StagedFiles(folder, what=f"the index of {folder}") as stage:
        stage.write_text(MANIFEST_JSON, json.dumps(manifest, indent=2) + "\n")
        buf = io.StringIO()
        writer = csv.DictWriter(buf, fieldnames=MANIFEST_COLUMNS, lineterminator="\n")
        writer.writeheader()
        writer.writerows({k: "" if r[k] is None else r[k] for k in MANIFEST_COLUMNS} for r in rows)
        staged_csv = stage.write_text(MANIFEST_CSV, buf.getvalue())
        card, warnings = build_croissant(
            folder, manifest, info or PublishInfo(), manifest_csv=staged_csv
        )
        stage.write_text(CROISSANT_FILE, json.dumps(card, indent=2) + "\n")
        layout = build_layout(
            {r["camera_topic"] for r in rows if r.get("camera_topic")},
            simulator=any(r.get("simulator") for r in rows),
        )
        stage.write_text(LAYOUT_FILE, json.dumps(layout, indent=2) + "\n")
        stage.write_text(DATASHEET, render(manifest, card))
    manifest["leftovers"] = [rel_path(folder, p) for p in parts]
    manifest["warnings"] = warnings
    return manifest


# -- check ------------------------------------------------------------------------------------
def _check_file(
    folder: Path,
    path: Path,
    entry: dict[str, Any] | None,
    sha256: Callable[[Path], str] = sha256_file,
) -> Iterator[str]:
    from recorder.naming import parse_name
    from recorder.typestore import TOPIC_TYPES, msgdef, validate_metadata
    from replay.source import open_log

    simulator = None
    try:
        with open_log(path) as rec:
            if rec.truncated:
                yield "incomplete: no valid MCAP footer (make it whole with rovlock recover)"
            simulator = "/sim/truth" in rec.topics
            version = str(rec.metadata.get("schema_version", ""))
            if version not in KNOWN_SCHEMA_VERSIONS:
                yield f"schema version {version or '(none)'!r} is not one this rovlock knows"
            else:
                try:
                    validate_metadata(rec.metadata)
                except RecorderError as exc:
                    yield str(exc)
            known = set(TOPIC_TYPES.values())
            for topic, (typename, _) in sorted(rec.topics.items()):
                if typename not in known:
                    yield f"topic {topic} has a message type rovlock does not know: {typename}"
                elif rec.schemas.get(typename, "").strip() != msgdef(typename).strip():
                    yield f"the recorded schema of {typename} is not rovlock's {version} one"
            mismatch = name_mismatch(path, rec.metadata)
            if mismatch:
                yield mismatch
            count = sum(1 for _ in rec.raw(skip_damaged=True))  # every chunk's CRC checked
            for d in rec.damage:
                yield f"damaged: {d.describe(rec.start_ns)}"
            total = sum(n for _, n in rec.topics.values())
            if count != total:
                yield f"only {count} of the {total} indexed messages could be read"
    except (RecorderError, ReplayError) as exc:
        yield f"does not open: {exc}"
    except Exception as exc:  # noqa: BLE001 - a damaged file must be reported, not crash
        yield f"cannot be read: {type(exc).__name__}: {exc}"
    try:
        parse_name(path.name, allow_truth=simulator is not False)
    except RecorderError as exc:
        yield f"name breaks the acquisition scheme: {exc}"
    if entry is None:
        yield f"not listed in {MANIFEST_JSON} (run rovlock dataset index)"
        return
    size = path.stat().st_size
    if entry.get("bytes") != size:
        yield f"size {size} bytes differs from the manifest's {entry.get('bytes')}"
    if entry.get("sha256") != sha256(path):
        yield "sha256 differs from the manifest: the file changed or is damaged"


def check_dataset(folder: str | os.PathLike[str]) -> tuple[list[Problem], int]:
    """(every problem found, number of recordings checked)."""
    folder = Path(folder)
    if not folder.is_dir():
        msg = f"{folder} is not a folder"
        raise ReplayError(msg)
    problems: list[Problem] = []
    entries: dict[str, dict[str, Any]] = {}
    try:
        manifest = read_manifest(folder)
        if manifest.get("manifest_version") != MANIFEST_VERSION:
            problems.append(
                Problem(
                    MANIFEST_JSON,
                    f"manifest version {manifest.get('manifest_version')!r} is not known",
                )
            )
        for e in manifest["recordings"]:
            if isinstance(e, dict) and isinstance(e.get("file"), str):
                if e["file"] in entries:  # a row twice: counted twice by every reader
                    what = "identical" if entries[e["file"]] == e else "different"
                    problems.append(
                        Problem(e["file"], f"listed twice in {MANIFEST_JSON} ({what} rows)")
                    )
                entries.setdefault(e["file"], e)
            else:
                problems.append(Problem(MANIFEST_JSON, f"entry without a file name: {e!r}"))
    except ReplayError as exc:
        problems.append(Problem(MANIFEST_JSON, str(exc)))
    if not (folder / DATASHEET).is_file():
        problems.append(Problem(DATASHEET, "missing (run rovlock dataset index)"))
    recordings, parts = scan(folder)
    for p in parts:
        what = "a recording never finished: rovlock recover it, then index again"
        if not p.name.endswith(PART_SUFFIX):
            what = "an unfinished export or file: remove it or run the export again"
        problems.append(Problem(rel_path(folder, p), f"leftover .part, {what}"))
    on_disk = {rel_path(folder, p) for p in recordings}
    for rel in sorted(set(entries) - on_disk):
        problems.append(Problem(rel, f"listed in {MANIFEST_JSON} but missing"))
    hashes: dict[Path, str] = {}

    def sha256(path: Path) -> str:  # each file hashed once per check
        if path not in hashes:
            hashes[path] = sha256_file(path)
        return hashes[path]

    for p in recordings:
        rel = rel_path(folder, p)
        problems.extend(Problem(rel, w) for w in _check_file(folder, p, entries.get(rel), sha256))
    first: dict[str, str] = {}
    for p in recordings:  # a copy under another name is not another acquisition
        rel, digest = rel_path(folder, p), sha256(p)
        if digest in first:
            problems.append(
                Problem(
                    rel,
                    f"the same bytes as {first[digest]}: a copy under "
                    "another name, not another acquisition",
                )
            )
        first.setdefault(digest, rel)
    problems.extend(
        Problem(rel, w) for rel, w in check_croissant(folder, sorted(on_disk), sha256=sha256)
    )
    problems.extend(Problem(LAYOUT_FILE, w) for w in check_layout(folder, entries))
    return problems, len(recordings)
