"""The MAVLink 2 signing key of a key file, read one way by the ground-station link and by
the simulator (which must not import the link: the layering contract in pyproject.toml)."""

from __future__ import annotations

import hashlib
import re
from pathlib import Path

from lockctl.errors import LockctlError


def load_signing_key(path: Path | str) -> bytes:
    """32 raw bytes, 64 hex digits, or a passphrase (SHA-256, as QGC/Mission Planner do)."""
    try:
        raw = Path(path).read_bytes()
    except OSError as exc:
        msg = f"signing key {path}: {exc.strerror or exc}"
        raise LockctlError(msg) from None
    if len(raw) == 32:
        return raw
    text = raw.decode("utf-8", "replace").strip()
    if re.fullmatch(r"[0-9a-fA-F]{64}", text):
        return bytes.fromhex(text)
    if not text:
        msg = f"signing key {path} is empty"
        raise LockctlError(msg)
    return hashlib.sha256(text.encode()).digest()
