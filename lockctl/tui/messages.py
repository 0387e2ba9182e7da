"""Messages of the terminal UI, as dataclasses.

Frames come from a worker thread through ``post_message`` only, and say
``can_replace`` so a busy event loop keeps just the newest and never falls behind
the engine; snapshots are polled by a timer (``engine.snapshot()`` is cheap).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from textual.message import Message

from lockctl.geometry import Box


@dataclass
class FrameReady(Message):
    """The newest camera frame (BGR, camera pixels) from the frame worker."""

    seq: int
    frame_bgr: np.ndarray

    def can_replace(self, message: Message) -> bool:
        return isinstance(message, FrameReady)


@dataclass
class EngineStarted(Message):
    """engine.start() returned: neutral MANUAL_CONTROL is flowing."""


@dataclass
class EngineFailed(Message):
    """engine.start() (or the engine later) failed; the UI stays up to show why."""

    error: str


@dataclass
class CommandDone(Message):
    """A blocking engine call finished in its worker; ``error`` is "" on success."""

    action: str
    error: str = ""


@dataclass
class BoxConfirmed(Message):
    """The operator confirmed the reference box (camera pixels) on the camera view."""

    box: Box


@dataclass
class DraftChanged(Message):
    """The box being drawn changed (None: cleared)."""

    box: Box | None

    def can_replace(self, message: Message) -> bool:
        return isinstance(message, DraftChanged)
