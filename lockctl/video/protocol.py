"""What the engine needs of a video source, and what every source is.

``open_source`` (``lockctl.video.sources``) returns a ``VideoSource``; the engine's video
pump reads it.  A source yields ``VideoFrame``s whose ``data`` is what gets recorded and
whose ``frame_bgr`` is the decode of exactly those bytes (the one rule of recording).
``counters`` (receive counters since it opened: RTP's packets, losses, restarts) and
``metadata`` (what the recording's session metadata says of the receive: jitter window,
damage policy) are empty where a source has none.
"""

from __future__ import annotations

from typing import Any, Protocol, runtime_checkable

from lockctl.video.frames import VideoFrame


@runtime_checkable
class VideoSource(Protocol):
    describe: str  # the URL or a few words, for people

    def open(self) -> None: ...
    def read(self, timeout_s: float) -> VideoFrame | None: ...
    def close(self) -> None: ...
    def counters(self) -> dict[str, int]: ...
    def metadata(self) -> dict[str, Any]: ...
