"""``croissant.json``: the dataset described in MLCommons Croissant 1.0 (JSON-LD).

Hugging Face, Kaggle and OpenML find and load datasets by their Croissant metadata, and
loaders read it with ``mlcroissant`` (``mlcroissant.Dataset("croissant.json")``).  What
``build_croissant`` writes, from the manifest ``rovlock dataset index`` has just made:

- the dataset's description: name, description, license, url, version, datePublished,
  creator (``--creator``, else the operators named in the session metadata), citeAs (the
  paper, and the dataset itself, as BibTeX), keywords;
- ``distribution``: every recording as a ``cr:FileObject`` (contentUrl relative to the
  dataset folder, encodingFormat, sha256 as in the manifest), ``manifest.csv``, and every
  replay or bench ``summary.csv`` found in the folder;
- ``recordSet``: ``recordings``, one record per recording with the manifest's columns
  (acquisition name, disturbance, object, tracker, repeat, duration, frames, processed
  frames, the live result, ...), keyed by ``file``; and one ``results`` record set per
  summary found, with its per-run columns;
- the Responsible AI (``rai:``) fields that rovlock can fill in: how the data was
  collected (simulator or vehicle, the protocol, the time frame), what was annotated and
  how, its limitations and biases, personal information, intended uses
  (``replay.dataset.croissant_rai``).

``check_croissant`` is ``rovlock dataset check``'s part: the file parses, conforms to
1.0, every FileObject exists with its sha256, every recording on disk is listed (else
the file is stale).
"""

from __future__ import annotations

import datetime as _dt
import json
import os
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from replay.dataset.croissant_rai import rai_fields

CROISSANT_FILE = "croissant.json"
CONFORMS_TO = "http://mlcommons.org/croissant/1.0"
MCAP_MEDIA_TYPE = "application/x-mcap"
DEFAULT_LICENSE = "CC-BY-4.0"
LICENSE_URLS = {
    "CC-BY-4.0": "https://creativecommons.org/licenses/by/4.0/",
    "CC-BY-SA-4.0": "https://creativecommons.org/licenses/by-sa/4.0/",
    "CC-BY-NC-4.0": "https://creativecommons.org/licenses/by-nc/4.0/",
    "CC0-1.0": "https://creativecommons.org/publicdomain/zero/1.0/",
    "ODbL-1.0": "https://opendatacommons.org/licenses/odbl/1-0/",
    "MIT": "https://opensource.org/license/mit",
}
PAPER_BIBTEX = (
    "@article{safa_benchmarking_trackers,\n"
    "  author = {Safa, A. and Aman, W. and Al-Zawqari, A. and Al-Kuwari, S.},\n"
    "  title = {Benchmarking Online Object Trackers for Underwater Robot Position Locking"
    " Applications}\n}"
)

#: the JSON-LD context of Croissant 1.0 (as mlcroissant writes it for 1.0 datasets)
CONTEXT: dict[str, Any] = {
    "@language": "en",
    "@vocab": "https://schema.org/",
    "citeAs": "cr:citeAs",
    "column": "cr:column",
    "conformsTo": "dct:conformsTo",
    "cr": "http://mlcommons.org/croissant/",
    "rai": "http://mlcommons.org/croissant/RAI/",
    "data": {"@id": "cr:data", "@type": "@json"},
    "dataType": {"@id": "cr:dataType", "@type": "@vocab"},
    "dct": "http://purl.org/dc/terms/",
    "equivalentProperty": "cr:equivalentProperty",
    "examples": {"@id": "cr:examples", "@type": "@json"},
    "extract": "cr:extract",
    "field": "cr:field",
    "fileProperty": "cr:fileProperty",
    "fileObject": "cr:fileObject",
    "fileSet": "cr:fileSet",
    "format": "cr:format",
    "includes": "cr:includes",
    "isLiveDataset": "cr:isLiveDataset",
    "jsonPath": "cr:jsonPath",
    "key": "cr:key",
    "md5": "cr:md5",
    "parentField": "cr:parentField",
    "path": "cr:path",
    "recordSet": "cr:recordSet",
    "references": "cr:references",
    "regex": "cr:regex",
    "repeated": "cr:repeated",
    "replace": "cr:replace",
    "samplingRate": "cr:samplingRate",
    "sc": "https://schema.org/",
    "separator": "cr:separator",
    "source": "cr:source",
    "subField": "cr:subField",
    "transform": "cr:transform",
}

#: Croissant data types of the manifest's columns (the rest are text)
MANIFEST_TYPES = {
    "repeat": "sc:Integer",
    "simulator": "sc:Boolean",
    "bytes": "sc:Integer",
    "start_ns": "sc:Integer",
    "duration_s": "sc:Float",
    "frames": "sc:Integer",
    "lock_segments": "sc:Integer",
    "processed_frames": "sc:Integer",
    "fail": "sc:Boolean",
    "tracker_fail": "sc:Boolean",
    "criterion_fail": "sc:Boolean",
    "discarded": "sc:Boolean",
    "first_failed_frame": "sc:Integer",
    "median_position_error_px": "sc:Float",
    "median_yaw_error_rad": "sc:Float",
    "drops": "sc:Integer",
}


@dataclass(frozen=True, kw_only=True)
class PublishInfo:
    """What a publisher chooses; "" means "not chosen" (a default, with a warning)."""

    name: str = ""  # default: the folder's name
    description: str = ""
    license: str = ""  # an SPDX id (CC-BY-4.0, ...) or a URL
    creator: str = ""  # default: the operators of the session metadata
    url: str = ""
    version: str = "1.0.0"
    date_published: str = ""  # ISO date; default: today


def _today() -> str:
    return _dt.date.today().isoformat()


Hasher = Callable[[Path], str]


def _sha256(path: Path) -> str:
    from replay.dataset.row import sha256_file

    return sha256_file(path)


def _column_types(path: Path) -> list[tuple[str, str]]:
    """(column, Croissant type) of a CSV, typed by what pandas makes of its values."""
    import pandas as pd

    df = pd.read_csv(path)
    out = []
    for col in df.columns:
        kind = df[col].dtype.kind
        if kind == "b":
            typ = "sc:Boolean"
        elif kind in "iu":
            typ = "sc:Integer"
        elif kind == "f":
            typ = "sc:Float"
        else:
            typ = "sc:Text"
        out.append((str(col), typ))
    return out


def _file_object(rel: str, fmt: str, sha256: str, description: str) -> dict[str, Any]:
    return {
        "@type": "cr:FileObject",
        "@id": rel,
        "name": rel,
        "description": description,
        "contentUrl": rel,
        "encodingFormat": fmt,
        "sha256": sha256,
    }


def _record_set(
    rid: str, description: str, file_id: str, columns: list[tuple[str, str]], key: str | None
) -> dict[str, Any]:
    rs: dict[str, Any] = {
        "@type": "cr:RecordSet",
        "@id": rid,
        "name": rid,
        "description": description,
        "field": [
            {
                "@type": "cr:Field",
                "@id": f"{rid}/{col}",
                "name": col,
                "dataType": typ,
                "source": {"fileObject": {"@id": file_id}, "extract": {"column": col}},
            }
            for col, typ in columns
        ],
    }
    if key is not None:
        rs["key"] = {"@id": f"{rid}/{key}"}
    return rs


def find_summaries(folder: Path) -> list[str]:
    """Replay or bench ``summary.csv`` files in the folder or one level below it."""
    found = [folder / "summary.csv", *sorted(folder.glob("*/summary.csv"))]
    return [p.relative_to(folder).as_posix() for p in found if p.is_file()]


def _operators(rows: list[dict[str, Any]]) -> list[str]:
    """The operators the manifest rows name (from each session's metadata), in order."""
    return list(dict.fromkeys(str(r["operator"]) for r in rows if r.get("operator")))


def build_croissant(
    folder: Path,
    manifest: dict[str, Any],
    info: PublishInfo,
    *,
    today: Callable[[], str] = _today,
    manifest_csv: Path | None = None,
) -> tuple[dict[str, Any], list[str]]:
    """(the croissant.json document, warnings for choices left at a placeholder).
    ``manifest_csv``: where the new manifest.csv is while it is staged (default: in folder)."""
    from replay.dataset.names import MANIFEST_CSV
    from replay.dataset.row import MANIFEST_COLUMNS

    rows = manifest["recordings"]
    warnings: list[str] = []
    name = info.name or manifest["dataset"]
    license_id = info.license or DEFAULT_LICENSE
    if not info.license:
        warnings.append(f"license left at the default {DEFAULT_LICENSE}: choose one with --license")
    creators = [info.creator] if info.creator else _operators(rows)
    if not creators:
        creators = ["unknown"]
        warnings.append("no creator: the session metadata names no operator; use --creator")
    url = info.url or f"https://example.org/datasets/{name}"
    if not info.url:
        warnings.append(f"url left at the placeholder {url}: give the dataset's page with --url")
    published = info.date_published or today()
    year = published[:4]
    dataset_bib = (
        f"@misc{{{name.replace('-', '_')}_{year},\n  author = {{{' and '.join(creators)}}},\n"
        f"  title = {{{name}: BlueROV2 vision-based position-locking recordings}},\n"
        f"  year = {{{year}}},\n  version = {{{info.version}}},\n  url = {{{url}}},\n"
        f"  note = {{recorded with {manifest['generated_by']}}}\n}}"
    )
    description = info.description or (
        f"{len(rows)} MCAP recordings of vision-based position locking of a BlueROV2 "
        "(Safa et al.): camera frames, attitude, tracker boxes, deviations and thrust "
        "commands of each session, with the session metadata; see README.md."
    )
    distribution = [
        _file_object(
            MANIFEST_CSV,
            "text/csv",
            _sha256(manifest_csv or folder / MANIFEST_CSV),
            "one row per recording: acquisition fields, checksum, live result",
        ),
        *(
            _file_object(
                r["file"],
                MCAP_MEDIA_TYPE,
                r["sha256"],
                f"recording {r['acquisition']} (MCAP, profile ros2, CDR messages)",
            )
            for r in rows
        ),
    ]
    columns = [(c, MANIFEST_TYPES.get(c, "sc:Text")) for c in MANIFEST_COLUMNS]
    record_sets = [
        _record_set(
            "recordings",
            "one record per recording (manifest.csv)",
            MANIFEST_CSV,
            columns,
            key="file",
        )
    ]
    for rel in find_summaries(folder):
        distribution.append(
            _file_object(
                rel, "text/csv", _sha256(folder / rel), "per-run results of a replay or bench"
            )
        )
        rid = "results" if "/" not in rel else f"results-{rel.rsplit('/', 1)[0]}"
        record_sets.append(
            _record_set(rid, f"per-run results ({rel})", rel, _column_types(folder / rel), key=None)
        )
    doc: dict[str, Any] = {
        "@context": CONTEXT,
        "@type": "sc:Dataset",
        "name": name,
        "description": description,
        "conformsTo": CONFORMS_TO,
        "license": LICENSE_URLS.get(license_id, license_id),
        "url": url,
        "version": info.version,
        "datePublished": published,
        "citeAs": f"{PAPER_BIBTEX}\n{dataset_bib}",
        "creator": [{"@type": "sc:Person", "name": c} for c in creators],
        "keywords": [
            "underwater robotics",
            "BlueROV2",
            "visual tracking",
            "position locking",
            "MCAP",
            "OpenCV trackers",
        ],
        **rai_fields(rows, manifest["generated_by"]),
        "distribution": distribution,
        "recordSet": record_sets,
    }
    return doc, warnings


# -- check ------------------------------------------------------------------------------------
def outside(folder: Path, rel: str) -> str | None:
    """Why ``rel`` (a FileObject's contentUrl) does not name a file inside ``folder``, or
    None: absolute, a URL, or ``..`` out of the folder (judged on the text: a symbolic link
    the dataset itself holds is its own business)."""
    if not rel or "://" in rel or rel.startswith("/") or Path(rel).is_absolute():
        return "is not a path relative to the dataset folder"
    norm = os.path.normpath(rel)
    if norm == ".." or norm.startswith(".." + os.sep) or "\0" in rel:
        return "points outside the dataset folder"
    return None


def check_croissant(
    folder: Path, recordings: list[str], *, sha256: Hasher = _sha256
) -> Iterator[tuple[str, str]]:
    """(path, problem) for croissant.json against the files (``recordings``: on disk);
    ``sha256`` hashes a file (``check_dataset`` passes one that hashes each file once)."""
    path = folder / CROISSANT_FILE
    if not path.is_file():
        yield CROISSANT_FILE, "missing (run rovlock dataset index)"
        return
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        yield CROISSANT_FILE, f"cannot be read: {exc}"
        return
    if not isinstance(doc, dict) or doc.get("conformsTo") != CONFORMS_TO:
        yield CROISSANT_FILE, f"does not conform to Croissant 1.0 (conformsTo {CONFORMS_TO})"
        return
    files = {
        f.get("contentUrl"): f
        for f in doc.get("distribution") or []
        if isinstance(f, dict) and f.get("@type") == "cr:FileObject"
    }
    for rel in recordings:
        if rel not in files:
            yield rel, f"not listed in {CROISSANT_FILE} (stale: run rovlock dataset index)"
    for rel, obj in sorted((k, v) for k, v in files.items() if isinstance(k, str)):
        if (why := outside(folder, rel)) is not None:
            yield rel, f"contentUrl {why}: refused, not read (croissant.json edited by hand?)"
            continue
        target = folder / rel
        if not target.is_file():
            yield rel, f"listed in {CROISSANT_FILE} but missing"
        elif obj.get("sha256") != sha256(target):
            yield rel, f"sha256 differs from {CROISSANT_FILE}: the file changed or is damaged"
