"""The files of a published dataset folder, by name (the index writes them; Croissant and
the datasheet name them)."""

from __future__ import annotations

MANIFEST_VERSION = 1
MANIFEST_JSON = "manifest.json"
MANIFEST_CSV = "manifest.csv"
DATASHEET = "README.md"
#: the first line of a datasheet rovlock wrote (and may therefore rewrite)
DATASHEET_MARK = "<!-- written by rovlock dataset index: rerun it rather than editing -->"
