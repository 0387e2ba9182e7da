"""The single-object-tracking sequence formats: OTB, GOT-10k and LaSOT (one place each).

Each sequence is one folder of numbered frames plus a ground-truth file of ``x,y,w,h``
lines in pixels (top-left corner, one line per frame).  What differs between formats:

========  ===============================  ===================  ==========================
format    frames                           ground truth         visibility
========  ===============================  ===================  ==========================
got10k    ``SEQ/00000001.jpg``             ``groundtruth.txt``  ``absence.label``,
                                                                ``cover.label`` (0..8),
                                                                ``cut_by_image.label``
otb       ``SEQ/img/0001.jpg``             ``groundtruth_rect.  none (NaN rows)
                                           txt``
lasot     ``CLASS/CLASS-N/img/00000001.    ``groundtruth.txt``  ``full_occlusion.txt``,
          jpg``                                                 ``out_of_view.txt``
========  ===============================  ===================  ==========================

rovlock adds a ``meta_info.ini`` to every sequence (GOT-10k's own metadata file: a
``[METAINFO]`` line, then ``key: value`` lines) and a ``list.txt`` of the sequences to
the dataset folder.  Readers here accept what the benchmarks ship: comma-, tab- or
space-separated ground truth, ``NaN`` rows and ``0,0,0,0`` rows for a target not in view.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from pathlib import Path

from replay.errors import ReplayError

FORMATS = ("got10k", "otb", "lasot")
#: the results layouts ``rovlock replay --results-format`` writes (the toolkits' own)
RESULTS_FORMATS = ("got10k", "otb")
META_FILE = "meta_info.ini"
LIST_FILE = "list.txt"
IMAGE_SUFFIXES = (".jpg", ".jpeg", ".png")


@dataclass(frozen=True)
class Layout:
    name: str
    groundtruth: str  # the ground-truth file, in the sequence folder
    img_dir: str  # the frames' folder inside the sequence folder ("" = the folder itself)
    digits: int  # frame file names: 1-based, zero-padded to this many digits
    absent_row: str  # the ground-truth row written for a target not in view

    def frame_name(self, index: int, suffix: str = ".jpg") -> str:
        """The file name of frame ``index`` (0-based) in this layout."""
        return f"{index + 1:0{self.digits}d}{suffix}"


LAYOUTS: dict[str, Layout] = {
    "got10k": Layout("got10k", "groundtruth.txt", "", 8, "0,0,0,0"),
    "otb": Layout("otb", "groundtruth_rect.txt", "img", 4, "nan,nan,nan,nan"),
    "lasot": Layout("lasot", "groundtruth.txt", "img", 8, "0,0,0,0"),
}


def layout(fmt: str) -> Layout:
    if fmt not in LAYOUTS:
        msg = f"unknown sequence format {fmt!r} (choose from {', '.join(FORMATS)})"
        raise ReplayError(msg)
    return LAYOUTS[fmt]


def number(v: float) -> str:
    """A coordinate as text that reads back to the same float: ``120`` or ``120.25``."""
    if not math.isfinite(v):
        return "nan"
    return str(int(v)) if float(v).is_integer() else repr(float(v))


def box_line(box: tuple[float, float, float, float] | None, fmt: str) -> str:
    """One ground-truth or results row, comma-separated (every toolkit reads commas)."""
    if box is None:
        return layout(fmt).absent_row
    return ",".join(number(v) for v in box)


def write_meta(path: Path, items: dict[str, object]) -> None:
    """GOT-10k's ``meta_info.ini``: ``[METAINFO]`` then one ``key: value`` a line (the
    toolkit's reader skips the first line and splits each other at ``': '``)."""
    lines = ["[METAINFO]"]
    for key, value in items.items():
        text = " ".join(str(value).split())  # one line each, whatever the value holds
        lines.append(f"{key}: {text}")
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")


def read_meta(path: Path) -> dict[str, str]:
    """``meta_info.ini`` as a dict (empty when the file is missing or not of this form)."""
    try:
        text = path.read_text(encoding="utf-8", errors="replace")
    except OSError:
        return {}
    out: dict[str, str] = {}
    for line in text.splitlines()[1:]:
        key, sep, value = line.partition(": ")
        if sep:
            out[key.strip()] = value.strip()
    return out


_SEP = re.compile(r"[,\t ]+")


def parse_box_line(text: str, where: str) -> tuple[float, float, float, float] | None:
    """One ground-truth line: x, y, w, h separated by commas, tabs or spaces.  None for a
    target not in view (a NaN row, or a zero width or height); ReplayError naming
    ``where`` (file:line) for anything else that is not four numbers."""
    fields = [f for f in _SEP.split(text.strip()) if f]
    if len(fields) != 4:
        msg = f"{where}: {len(fields)} values, not 4 (x,y,w,h): {text.strip()[:60]!r}"
        raise ReplayError(msg)
    try:
        x, y, w, h = (float(f) for f in fields)
    except ValueError:
        msg = f"{where}: not a number in {text.strip()[:60]!r} (x,y,w,h expected)"
        raise ReplayError(msg) from None
    if any(math.isnan(v) for v in (x, y, w, h)):
        return None
    if not all(math.isfinite(v) for v in (x, y, w, h)):
        msg = f"{where}: an infinite value in {text.strip()[:60]!r}"
        raise ReplayError(msg)
    if w < 0 or h < 0:
        msg = f"{where}: negative size w={number(w)} h={number(h)}"
        raise ReplayError(msg)
    if w == 0 or h == 0:
        return None
    return (x, y, w, h)


def parse_flags(path: Path, frames: int) -> list[int] | None:
    """A visibility file (one integer a frame, one a line or comma-separated on one
    line): the values, or None when the file is missing.  ReplayError (file:line) when it
    is malformed or has another count than ``frames``."""
    if not path.is_file():
        return None
    values: list[int] = []
    text = path.read_text(encoding="utf-8", errors="replace")
    for n, line in enumerate(text.splitlines(), 1):
        for field in (f for f in _SEP.split(line.strip()) if f):
            try:
                values.append(int(float(field)))
            except ValueError:
                msg = f"{path}:{n}: not a number: {field[:30]!r}"
                raise ReplayError(msg) from None
    if len(values) != frames:
        msg = f"{path}: {len(values)} values for {frames} frames"
        raise ReplayError(msg)
    return values


def natural_key(name: str) -> tuple[object, ...]:
    """Sort ``2.jpg`` before ``10.jpg`` (ffmpeg's ``%d`` names) and keep padded order."""
    return tuple(int(t) if t.isdigit() else t for t in re.split(r"(\d+)", name))
