"""Acquisition names: the paper's file-name scheme, with repeats.

``{no|bubble|with}-disturb-{object}-{tracker}[-rN].mcap`` (grammar in
``schema/acquisition-name.ebnf``, the same as one regex in ``schema/acquisition-name.regex``):

- disturbance: ``no``, ``bubble`` or ``with``;
- object: ``s`` (the structure), ``l`` (the ladder) or a lowercase alphanumeric code of at most
  32 characters;
- tracker: one of the seven (``boosting mil medianflow mosse tld kcf csrt``), ``truth``, the
  simulator's oracle tracker, or a plugin tracker's name (a lowercase letter, then lowercase
  letters and digits, at most 32 characters: ``lockctl.trackers.registry``).  ``truth`` is
  valid for simulator recordings only: pass ``allow_truth=False`` wherever the recording
  comes from a real vehicle (the default accepts it, so tools that read any dataset can
  parse every name);
- ``-rN``, N >= 2, for the N-th repeat of the same experiment; the first has no suffix.

While a file is being written it is ``NAME.mcap.part``; ``next_free_path`` never returns a name
whose ``.mcap`` or ``.mcap.part`` exists, and ``create_part`` creates that ``.part`` atomically,
moving on to the next repeat when a concurrent session took the name first.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any, BinaryIO

from recorder.errors import RecorderError
from recorder.files import STAGING_SUFFIX, create_exclusive, part_path_for

#: the seven trackers of the paper, canonical names (kept here: recorder imports no lockctl)
TRACKERS = ("boosting", "mil", "medianflow", "mosse", "tld", "kcf", "csrt")
#: the simulator's oracle tracker
TRUTH = "truth"
#: the tracker field of a recording ``rovlock import`` made from a tracking sequence: its
#: boxes are the sequence's results, no tracker of ours made them
IMPORTED = "imported"
DISTURBANCES = ("no", "bubble", "with")
#: the paper's two objects: s the beam structure, l the ladder
OBJECTS = ("s", "l")
#: a finished recording
SUFFIX = ".mcap"
#: a recording being written (or cut short by a crash: ``rovlock recover`` finishes it)
PART_SUFFIX = SUFFIX + STAGING_SUFFIX
#: every file a recordings folder lists: finished and unfinished
RECORDING_SUFFIXES = (SUFFIX, PART_SUFFIX)
MAX_OBJECT_LEN = 32
#: a plugin tracker's name (the seven and truth match it too)
_TRACKER_RE = re.compile(r"[a-z][a-z0-9]{0,31}")
#: how many repeats next_free_path tries before it gives up
MAX_REPEAT = 9999

_OBJECT_RE = re.compile(rf"[a-z0-9]{{1,{MAX_OBJECT_LEN}}}")
NAME_RE = re.compile(
    r"(?P<disturbance>no|bubble|with)-disturb-(?P<object>[a-z0-9]{1,32})-"
    r"(?P<tracker>[a-z][a-z0-9]{0,31})"
    r"(?:-r(?P<repeat>[2-9]|[1-9][0-9]+))?\.mcap"
)


def _check(disturbance: str, object: str, tracker: str, repeat: int, allow_truth: bool) -> None:
    if disturbance not in DISTURBANCES:
        msg = f"disturbance {disturbance!r} is not one of {', '.join(DISTURBANCES)}"
        raise RecorderError(msg)
    if not isinstance(object, str) or not _OBJECT_RE.fullmatch(object):
        msg = (
            f"object {object!r} is not s, l or a lowercase alphanumeric code "
            f"of 1-{MAX_OBJECT_LEN} characters"
        )
        raise RecorderError(msg)
    if tracker == TRUTH and not allow_truth:
        msg = "tracker 'truth' (the simulator's oracle) is valid for simulator recordings only"
        raise RecorderError(msg)
    if not isinstance(tracker, str) or not _TRACKER_RE.fullmatch(tracker):
        msg = (
            f"tracker {tracker!r} is not one of {', '.join(TRACKERS)}, truth in simulation, "
            "or a plugin's name (lowercase letters and digits)"
        )
        raise RecorderError(msg)
    if isinstance(repeat, bool) or not isinstance(repeat, int) or repeat < 1:
        msg = f"repeat {repeat!r} is not a whole number >= 1"
        raise RecorderError(msg)


@dataclass(frozen=True)
class AcquisitionName:
    """One acquisition: ``AcquisitionName("with", "s", "csrt", 2).filename`` is
    ``with-disturb-s-csrt-r2.mcap``.  Validated on creation (RecorderError with the reason);
    ``truth`` is accepted here, use ``check(allow_truth=False)`` for real-vehicle recordings."""

    disturbance: str
    object: str
    tracker: str
    repeat: int = 1

    def __post_init__(self) -> None:
        _check(self.disturbance, self.object, self.tracker, self.repeat, True)

    def check(self, *, allow_truth: bool = True) -> AcquisitionName:
        """Raise RecorderError if the name is not valid where ``truth`` is (not) allowed."""
        _check(self.disturbance, self.object, self.tracker, self.repeat, allow_truth)
        return self

    @property
    def stem(self) -> str:
        """The name without suffix, e.g. ``no-disturb-l-kcf`` (the paper's acquisition name)."""
        rep = f"-r{self.repeat}" if self.repeat > 1 else ""
        return f"{self.disturbance}-disturb-{self.object}-{self.tracker}{rep}"

    @property
    def experiment(self) -> str:
        """The experiment without the repeat: ``no-disturb-l-kcf`` for every repeat of it."""
        return f"{self.disturbance}-disturb-{self.object}-{self.tracker}"

    @property
    def filename(self) -> str:
        return self.stem + SUFFIX

    @property
    def part_filename(self) -> str:
        return self.stem + PART_SUFFIX

    @property
    def simulated_only(self) -> bool:
        """True for names only a simulator recording may have (tracker ``truth``)."""
        return self.tracker == TRUTH

    def with_repeat(self, repeat: int) -> AcquisitionName:
        return AcquisitionName(self.disturbance, self.object, self.tracker, repeat)

    def __str__(self) -> str:
        return self.filename


def finished_name(name: str) -> str:
    """``NAME.mcap.part`` -> ``NAME.mcap`` (the name the recording gets when finished);
    any other name unchanged."""
    return name.removesuffix(STAGING_SUFFIX) if name.endswith(PART_SUFFIX) else name


def recording_stem(name: str) -> str | None:
    """``NAME`` of ``NAME.mcap`` or ``NAME.mcap.part``; None for any other file name."""
    for suffix in (PART_SUFFIX, SUFFIX):
        if name.endswith(suffix):
            return name.removesuffix(suffix)
    return None


def format_name(
    disturbance: str, object: str, tracker: str, repeat: int = 1, *, allow_truth: bool = True
) -> str:
    """The file name of an acquisition, e.g. ``format_name("no", "s", "mil")``."""
    return (
        AcquisitionName(disturbance, object, tracker, repeat)
        .check(allow_truth=allow_truth)
        .filename
    )


def _reason(name: str) -> str:
    """Why ``name`` (a file name) does not follow the scheme: the first part that is wrong."""
    name = finished_name(name)
    if not name.endswith(SUFFIX):
        return "it does not end in .mcap"
    stem = name[: -len(SUFFIX)]
    head, sep, rest = stem.partition("-disturb-")
    if not sep:
        return "it has no '-disturb-' after the disturbance"
    if head not in DISTURBANCES:
        return f"disturbance {head!r} is not one of {', '.join(DISTURBANCES)}"
    parts = rest.split("-")
    if len(parts) < 2:
        return "it needs {object}-{tracker} after '-disturb-'"
    obj, tracker, *more = parts
    if not _OBJECT_RE.fullmatch(obj):
        return f"object {obj!r} is not s, l or a lowercase alphanumeric code of 1-32 characters"
    if not _TRACKER_RE.fullmatch(tracker):
        return (
            f"tracker {tracker!r} is not one of {', '.join(TRACKERS)}, truth in simulation, "
            "or a plugin's name (lowercase letters and digits)"
        )
    if len(more) > 1:
        return f"unexpected {'-'.join(more)!r} after the tracker (only -rN may follow)"
    if more:
        rep = more[0]
        if not re.fullmatch(r"r[0-9]+", rep):
            return f"{rep!r} after the tracker is not a repeat -rN"
        if rep[1] == "0" or int(rep[1:]) < 2:
            return (
                f"repeat {rep!r}: N is at least 2 (the first run has no -rN) and has no leading 0"
            )
    return "it does not follow {no|bubble|with}-disturb-{object}-{tracker}[-rN].mcap"


def parse_name(text: str | Path, *, allow_truth: bool = True) -> AcquisitionName:
    """Parse a file name (or path: only its last part counts) of the scheme.

    Accepts ``NAME.mcap`` and the in-progress ``NAME.mcap.part``.  With
    ``allow_truth=False`` (a real-vehicle recording) the tracker ``truth`` is rejected.
    RecorderError with a one-line reason for anything else.
    """
    name = Path(text).name if isinstance(text, Path) else str(text).rsplit("/", 1)[-1]
    match = NAME_RE.fullmatch(finished_name(name))
    if match is None:
        msg = f"{name!r} is not an acquisition name: {_reason(name)}"
        raise RecorderError(msg)
    acq = AcquisitionName(
        match["disturbance"], match["object"], match["tracker"], int(match["repeat"] or 1)
    )
    try:
        return acq.check(allow_truth=allow_truth)
    except RecorderError as exc:
        msg = f"{name!r}: {exc}"
        raise RecorderError(msg) from None


def _taken(folder: Path, acq: AcquisitionName) -> bool:
    return (folder / acq.filename).exists() or (folder / acq.part_filename).exists()


def next_free_path(
    folder: str | Path,
    disturbance: str,
    object: str,
    tracker: str,
    *,
    allow_truth: bool = True,
) -> Path:
    """The path of the next repeat of this experiment in ``folder`` that does not exist yet.

    The first run gets no suffix, the next ``-r2``, ``-r3``, ...: one past the highest repeat
    already present (as ``.mcap`` or ``.mcap.part``), so a deleted middle repeat is not reused
    and the numbers keep the recording order.  The folder must exist and be a directory.
    This only chooses a name: the writer must still create the file exclusively (``open(...,
    "xb")``), which is what makes "never overwrite" hold against a concurrent writer.
    """
    folder = Path(folder)
    acq = AcquisitionName(disturbance, object, tracker).check(allow_truth=allow_truth)
    if not folder.exists():
        msg = f"recording folder {folder} does not exist"
        raise RecorderError(msg)
    if not folder.is_dir():
        msg = f"recording folder {folder} is not a directory"
        raise RecorderError(msg)
    highest = 0
    for entry in folder.glob(f"{acq.experiment}*"):
        name = entry.name
        try:
            other = parse_name(name)
        except RecorderError:
            continue
        if other.experiment == acq.experiment:
            highest = max(highest, other.repeat)
    repeat = highest + 1
    while repeat <= MAX_REPEAT:
        candidate = acq.with_repeat(repeat)
        if not _taken(folder, candidate):
            return folder / candidate.filename
        repeat += 1
    msg = f"{folder}: more than {MAX_REPEAT} repeats of {acq.experiment}"
    raise RecorderError(msg)


#: names ``create_part`` tries before giving up (each one taken by another session)
NAME_ATTEMPTS = 100


def create_part(
    path: Path, metadata: dict[str, Any], *, opener: Any = None, next_free: bool = False
) -> tuple[BinaryIO, Path, dict[str, Any]]:
    """Create ``NAME.mcap.part`` exclusively: (the open file, the name, the metadata).

    Without ``next_free`` a taken name is an error.  With it, a name another session took
    meanwhile (two locks started at the same moment into one folder: its ``.part`` exists,
    or its ``.mcap`` appeared) moves this one to the next free repeat, and the metadata's
    acquisition name and repeat follow: choosing the name and creating the file are one
    atomic step (``O_EXCL``), retried.
    """
    for _ in range(NAME_ATTEMPTS):
        part = part_path_for(path)
        fh = None
        if not path.exists():
            hint = "an unfinished recording? see rovlock recover"
            taken = None if next_free else f"{part} exists already ({hint})"
            fh = create_exclusive(
                part,
                taken=taken,
                opener=opener,
                cannot=f"cannot record {path.name} in {path.parent}",
            )
            if fh is not None and path.exists():  # finished by another between check and create
                fh.close()
                part.unlink(missing_ok=True)
                fh = None
        if fh is not None:
            return fh, path, metadata
        if not next_free:
            msg = f"{path} exists already; it is never overwritten"
            raise RecorderError(msg)
        acq = parse_name(path.name)
        path = next_free_path(path.parent, acq.disturbance, acq.object, acq.tracker)
        said = dict(metadata.get("acquisition") or {})
        said.update(name=path.name, repeat=parse_name(path.name).repeat)
        metadata = {**metadata, "acquisition": said}
    msg = f"{path.parent}: {NAME_ATTEMPTS} names in a row were taken by other sessions"
    raise RecorderError(msg, status=1)
