"""Read and check a tracking sequence folder (OTB, GOT-10k, LaSOT) before importing it.

Everything is checked before anything is written: the frames (JPEG or PNG files, one
kind, one size, each one decodable), the ground truth (one ``x,y,w,h`` line per frame,
commas, tabs or spaces; a ``NaN`` row or a zero width or height: the target is not in
view; a negative size or a non-number: an error), the visibility files where the format
has them.  A ground-truth file of a single line (GOT-10k's test set: the first frame's
box only) is read as the box to lock on, with no truth for the other frames.  Errors are
one ``ReplayError`` line naming the file (and the line).
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from recorder.read.decode import PNG_SIGNATURE
from replay.errors import ReplayError
from replay.export.seq_formats import (
    IMAGE_SUFFIXES,
    LAYOUTS,
    LIST_FILE,
    META_FILE,
    natural_key,
    parse_box_line,
    parse_flags,
    read_meta,
)

BoxT = tuple[float, float, float, float]


@dataclass(frozen=True)
class Sequence:
    folder: Path
    fmt: str  # otb | got10k | lasot
    images: tuple[Path, ...]
    image_fmt: str  # jpeg | png
    size: tuple[int, int]  # width, height
    init: BoxT  # the first frame's box (the lock)
    boxes: tuple[BoxT | None, ...] | None  # per frame, None = not in view; None = no truth
    groundtruth: Path
    sha256: str
    meta: dict[str, str]  # meta_info.ini, when the folder has one

    @property
    def name(self) -> str:
        return self.folder.name


def sequence_folders(paths: list[Path]) -> list[Path]:
    """The sequence folders named: a folder with a ``list.txt`` (a dataset, GOT-10k's
    layout; LaSOT's ``CLASS-N`` names are found under ``CLASS/``) gives the listed ones."""
    out: list[Path] = []
    for p in paths:
        if not p.is_dir():
            msg = f"{p}: not a folder (a sequence is a folder of frames and its ground truth)"
            raise ReplayError(msg)
        listing = p / LIST_FILE
        if listing.is_file() and not _has_groundtruth(p):
            for n, line in enumerate(listing.read_text(encoding="utf-8").splitlines(), 1):
                name = line.strip()
                if not name:
                    continue
                seq = p / name
                if not seq.is_dir():
                    seq = p / name.rsplit("-", 1)[0] / name  # LaSOT: CLASS/CLASS-N
                if not seq.is_dir():
                    msg = f"{listing}:{n}: sequence {name!r} has no folder in {p}"
                    raise ReplayError(msg)
                out.append(seq)
        else:
            out.append(p)
    return out


def _has_groundtruth(folder: Path) -> bool:
    return any((folder / lay.groundtruth).is_file() for lay in LAYOUTS.values())


def detect_format(folder: Path) -> str:
    """otb (``groundtruth_rect.txt``), lasot (``img/`` and ``groundtruth.txt`` with its
    visibility files), got10k (``groundtruth.txt`` beside the frames)."""
    if any(folder.glob("groundtruth_rect*.txt")):
        return "otb"
    if (folder / "groundtruth.txt").is_file():
        if (folder / "img").is_dir() and not _images(folder):
            return "lasot"
        return "got10k"
    msg = (
        f"{folder}: no groundtruth.txt or groundtruth_rect.txt: "
        "not an OTB, GOT-10k or LaSOT sequence"
    )
    raise ReplayError(msg)


def _images(folder: Path) -> list[Path]:
    if not folder.is_dir():
        return []
    found = [p for p in folder.iterdir() if p.is_file() and p.suffix.lower() in IMAGE_SUFFIXES]
    return sorted(found, key=lambda p: natural_key(p.name))


def _groundtruth(folder: Path, fmt: str) -> Path:
    if fmt == "otb":  # groundtruth_rect.txt; a multi-target one has .1, .2, ...: the first
        found = sorted(folder.glob("groundtruth_rect*.txt"), key=lambda p: natural_key(p.name))
        if found:
            return found[0]
    path = folder / LAYOUTS[fmt].groundtruth
    if not path.is_file():
        msg = f"{folder}: no {LAYOUTS[fmt].groundtruth} (a {fmt} sequence has one)"
        raise ReplayError(msg)
    return path


def read_sequence(folder: Path, fmt: str = "auto") -> Sequence:
    """The checked sequence of ``folder``; ReplayError naming the file (and line)."""
    if fmt == "auto":
        fmt = detect_format(folder)
    if fmt not in LAYOUTS:
        msg = f"unknown format {fmt!r} (auto, {', '.join(LAYOUTS)})"
        raise ReplayError(msg)
    img_dir = folder / LAYOUTS[fmt].img_dir
    images = _images(img_dir) or (_images(folder) if fmt == "otb" else [])
    if not images:
        msg = f"{img_dir}: no images (*.jpg, *.jpeg, *.png)"
        raise ReplayError(msg)
    image_fmt, size = _check_images(images)
    gt = _groundtruth(folder, fmt)
    raw = gt.read_bytes()
    text = raw.decode("utf-8", errors="replace")
    lines = [(n, line) for n, line in enumerate(text.splitlines(), 1) if line.strip()]
    if not lines:
        msg = f"{gt}: empty (one x,y,w,h line per frame expected)"
        raise ReplayError(msg)
    if len(lines) not in (1, len(images)):  # the line: the first one too many, or the last
        at = lines[min(len(images), len(lines) - 1)][0]
        msg = f"{gt}:{at}: {len(lines)} lines for {len(images)} frames in {img_dir} (one a frame)"
        raise ReplayError(msg)
    boxes = [parse_box_line(line, f"{gt}:{n}") for n, line in lines]
    init = boxes[0]
    if init is None:
        msg = (
            f"{gt}:{lines[0][0]}: the first frame has no box (NaN or zero size): nothing to lock on"
        )
        raise ReplayError(msg)
    truth: tuple[BoxT | None, ...] | None = None
    if len(lines) == len(images):
        hidden = _hidden(folder, fmt, len(images))
        truth = tuple(None if h else b for b, h in zip(boxes, hidden, strict=True))
    return Sequence(
        folder=folder,
        fmt=fmt,
        images=tuple(images),
        image_fmt=image_fmt,
        size=size,
        init=init,
        boxes=truth,
        groundtruth=gt,
        sha256=hashlib.sha256(raw).hexdigest(),
        meta=read_meta(folder / META_FILE),
    )


def _hidden(folder: Path, fmt: str, n: int) -> list[bool]:
    """Per frame: the format's visibility files say the target is not in view."""
    hidden = [False] * n
    if fmt == "got10k":
        absence = parse_flags(folder / "absence.label", n)
        cover = parse_flags(folder / "cover.label", n)
        for i in range(n):
            hidden[i] = bool(absence and absence[i]) or (cover is not None and cover[i] == 0)
    elif fmt == "lasot":
        occl = parse_flags(folder / "full_occlusion.txt", n)
        oov = parse_flags(folder / "out_of_view.txt", n)
        for i in range(n):
            hidden[i] = bool(occl and occl[i]) or bool(oov and oov[i])
    return hidden


def image_kind(data: bytes) -> str:
    if data[:2] == b"\xff\xd8":
        return "jpeg"
    if data[:8] == PNG_SIGNATURE:
        return "png"
    return ""


def _check_images(images: list[Path]) -> tuple[str, tuple[int, int]]:
    """(jpeg or png, (width, height)): every image decodes, all of one kind and size."""
    kind, size = "", (0, 0)
    for p in images:
        try:
            data = p.read_bytes()
        except OSError as exc:
            msg = f"{p}: cannot read: {exc.strerror or exc}"
            raise ReplayError(msg) from None
        this = image_kind(data)
        img = cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_COLOR) if this else None
        if img is None:
            msg = f"{p}: not a readable JPEG or PNG image"
            raise ReplayError(msg)
        h, w = img.shape[:2]
        if not kind:
            kind, size = this, (w, h)
        elif this != kind:
            msg = f"{p}: a {this.upper()} among {kind.upper()} frames (one kind a sequence)"
            raise ReplayError(msg)
        elif (w, h) != size:
            msg = (
                f"{p}: {w}x{h}, the frames before it are {size[0]}x{size[1]} (one size a sequence)"
            )
            raise ReplayError(msg)
    return kind, size
