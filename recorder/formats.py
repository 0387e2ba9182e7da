"""The camera frame formats a recording holds, one table: ``FRAME_FORMATS``.

A ``FrameRecord``'s ``fmt`` names its entry: the topic and message type it is recorded
on, its media type (for viewers and exports), whether a decoder must be fed every frame
in order from a keyframe (H.264) or takes each frame alone (JPEG), and its keyframe
test.  The recorder's conversion, the camera topics, replay's decoding, the Rerun export
and the metadata read it here; a new format is one entry plus its message conversion
(``recorder/convert.py``) and its decoder (``lockctl.video.frames.frame_decoder``).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from recorder.errors import RecorderError
from recorder.h264 import is_keyframe


@dataclass(frozen=True)
class FrameFormat:
    name: str  # FrameRecord.fmt, the session metadata's video.format
    topic: str
    msgtype: str
    media_type: str
    in_order: bool  # a decoder with state, fed every frame from a keyframe on
    keyframe: Callable[[bytes], bool]


FRAME_FORMATS: dict[str, FrameFormat] = {
    f.name: f
    for f in (
        FrameFormat(
            "jpeg",
            "/camera/image/compressed",
            "sensor_msgs/msg/CompressedImage",
            "image/jpeg",
            in_order=False,
            keyframe=lambda data: True,
        ),
        FrameFormat(  # an imported PNG sequence (rovlock import), its bytes as they were
            "png",
            "/camera/image/compressed",
            "sensor_msgs/msg/CompressedImage",
            "image/png",
            in_order=False,
            keyframe=lambda data: True,
        ),
        FrameFormat(
            "h264",
            "/camera/video",
            "foxglove_msgs/msg/CompressedVideo",
            "video/h264",
            in_order=True,
            keyframe=is_keyframe,
        ),
    )
}
#: the topics a recorded camera frame can be on, the one definition
CAMERA_TOPICS: tuple[str, ...] = tuple(dict.fromkeys(f.topic for f in FRAME_FORMATS.values()))


def frame_format(name: str) -> FrameFormat:
    try:
        return FRAME_FORMATS[name]
    except KeyError:
        msg = f"unknown frame format {name!r} ({' or '.join(FRAME_FORMATS)})"
        raise RecorderError(msg) from None
