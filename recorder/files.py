"""Writing files without ever leaving a half-written one or replacing someone else's.

Three ways a rovlock command writes, each crash- and disk-full-safe:

- ``create_exclusive``: a new file that must not exist yet (a recording's ``.part``, a
  recovery's ``.recovering``): created with ``O_EXCL``, so two writers can never share it;
- ``publish``: the finished temporary file gets its final name, never over an existing file
  (a hard link, which fails when the name exists);
- ``StagedFiles``: new versions of several files of one folder (a manifest and its CSV, a
  results folder) are written beside it first and renamed over the old ones only when every
  one was written: a disk full or a signal half-way leaves the old files as they were and no
  temporary behind.

Errors are RecorderError with a one-line message; a fault of the disk (ENOSPC, EIO, a file
size limit) has ``status`` 1, the exit status of a fault while working.
"""

from __future__ import annotations

import json
import os
import shutil
from pathlib import Path
from typing import Any, BinaryIO, overload

from recorder.errors import RecorderError, RovlockError

STAGING_PREFIX = ".rovlock-staging-"
#: what any file being written carries until ``publish`` gives it its final name (a
#: recording's ``NAME.mcap.part``, an export's ``NAME.bag.part``); the suffix of a recording
#: in progress as a whole is ``recorder.naming.PART_SUFFIX``
STAGING_SUFFIX = ".part"


def part_path_for(path: str | os.PathLike[str]) -> Path:
    """The name a file is written under until published: ``NAME.mcap`` -> ``NAME.mcap.part``."""
    path = Path(path)
    return path.with_name(path.name + STAGING_SUFFIX)


def final_path_for(part: str | os.PathLike[str]) -> Path | None:
    """The inverse of ``part_path_for``: ``NAME.mcap.part`` -> ``NAME.mcap``; None when
    ``part`` is not a staged name (no ``.part`` suffix, or nothing before it)."""
    part = Path(part)
    if not part.name.endswith(STAGING_SUFFIX) or part.name == STAGING_SUFFIX:
        return None
    return part.with_name(part.name.removesuffix(STAGING_SUFFIX))


def describe(exc: OSError) -> str:
    """``No space left on device``, not ``[Errno 28] No space left on device: '/x'``."""
    return exc.strerror or str(exc)


def open_exclusive(path: Path) -> BinaryIO:
    """Create ``path`` for binary writing; FileExistsError when it exists (atomic)."""
    return open(path, "xb")


@overload
def create_exclusive(path: Path, *, taken: str, cannot: str, opener: Any = None) -> BinaryIO: ...
@overload
def create_exclusive(
    path: Path, *, taken: None, cannot: str, opener: Any = None
) -> BinaryIO | None: ...
def create_exclusive(
    path: Path, *, taken: str | None, cannot: str, opener: Any = None
) -> BinaryIO | None:
    """``open_exclusive(path)`` (or ``opener``) with one-line errors: ``taken`` when the file
    exists already (with ``taken=None``: return None, the caller picks another name),
    ``cannot: REASON`` (status 1) when the disk refuses."""
    try:
        return (opener or open_exclusive)(path)
    except FileExistsError:
        if taken is None:
            return None
        raise RecorderError(taken) from None
    except OSError as exc:
        msg = f"{cannot}: {describe(exc)}"
        raise RecorderError(msg, status=1) from None


def publish(part: Path, final: Path) -> None:
    """Give the finished ``part`` its ``final`` name, never replacing an existing file.

    A hard link fails when ``final`` exists (atomic, no race); on filesystems without
    hard links (FAT, some network shares) it checks, then renames.
    """
    try:
        try:
            os.link(part, final)
        except FileExistsError:
            raise
        except OSError:
            if final.exists():
                raise FileExistsError(17, "File exists") from None
            os.rename(part, final)
        else:
            part.unlink()
    except FileExistsError:
        msg = f"{final} exists already (it appeared meanwhile); the data is kept as {part}"
        raise RecorderError(msg) from None
    except OSError as exc:
        msg = f"cannot rename {part} to {final.name}: {describe(exc)}; the data is kept there"
        raise RecorderError(msg, status=1) from None


class StagedFiles:
    """New versions of files of ``folder``, all or nothing (see the module docstring).

    ::

        with StagedFiles(folder) as stage:
            stage.write_text("manifest.json", text)
            frames.to_parquet(stage.path("frames/x.parquet"))
        # here every staged file has replaced its old version; on an exception none has

    The staging folder is ``folder/.rovlock-staging-PID`` (hidden, on the same filesystem,
    so the final renames are atomic); ``root`` is that folder, for code that writes a whole
    tree under a folder it is given.  ``replaces`` names old files (relative paths) that
    the new set supersedes: they are removed at commit, not before.
    """

    def __init__(self, folder: str | os.PathLike[str], *, what: str = "") -> None:
        self.folder = Path(folder)
        self.root = self.folder / f"{STAGING_PREFIX}{os.getpid()}"
        self.what = what or str(self.folder)
        self.replaces: list[Path] = []
        self.written: list[Path] = []

    def __enter__(self) -> StagedFiles:
        shutil.rmtree(self.root, ignore_errors=True)  # our own, from a killed run of this pid
        try:
            self.root.mkdir(parents=True)
        except OSError as exc:
            self._fail(exc)
        return self

    def __exit__(self, exc_type: object, exc: object, tb: object) -> None:
        if exc_type is not None:
            self.abort()
            if isinstance(exc, OSError):
                self._fail(exc)
            return
        self.commit()

    def path(self, rel: str | os.PathLike[str]) -> Path:
        """Where to write the new version of ``folder/rel`` (its folder is created)."""
        out = self.root / rel
        out.parent.mkdir(parents=True, exist_ok=True)
        return out

    def write_text(self, rel: str | os.PathLike[str], text: str) -> Path:
        path = self.path(rel)
        path.write_text(text, encoding="utf-8")
        return path

    def commit(self) -> list[Path]:
        """Every staged file to its final place; the superseded ones removed."""
        staged: list[Path] = []
        try:
            staged = sorted(p for p in self.root.rglob("*") if p.is_file())
            for path in staged:
                final = self.folder / path.relative_to(self.root)
                final.parent.mkdir(parents=True, exist_ok=True)
                os.replace(path, final)
                self.written.append(final)
            for rel in self.replaces:
                old = self.folder / rel
                if old not in self.written:
                    old.unlink(missing_ok=True)
        except OSError as exc:
            self.abort()
            done = f"{len(self.written)} of {len(staged)} files" if self.written else "nothing"
            msg = f"cannot write {self.what}: {describe(exc)}; {done} replaced"
            raise RecorderError(msg, status=1) from None
        self.abort()  # the empty staging folders
        return self.written

    def abort(self) -> None:
        shutil.rmtree(self.root, ignore_errors=True)

    def _fail(self, exc: OSError) -> None:
        msg = f"cannot write {self.what}: {describe(exc)}; nothing was changed there"
        raise RecorderError(msg, status=1) from None


def read_json(path: Path, what: str, error: type[RovlockError] = RecorderError) -> Any:
    """The JSON document in ``path``; ``error`` with one line naming ``what`` ("gains
    file") when it cannot be read, is not UTF-8 or is not JSON."""
    try:
        return json.loads(Path(path).read_text(encoding="utf-8"))
    except OSError as exc:
        msg = f"cannot read {what} {path}: {exc.strerror or exc}"
        raise error(msg) from None
    except json.JSONDecodeError as exc:
        msg = f"{what} {path} is not JSON: {exc.msg} at line {exc.lineno}"
        raise error(msg) from None
    except UnicodeDecodeError as exc:
        msg = f"{what} {path} is not UTF-8 text (byte {exc.start}): not a JSON file"
        raise error(msg) from None
