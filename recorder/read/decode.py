"""Messages back into ``recorder.records``: the inverse of ``recorder.convert``.

``RawMessage`` is one message as stored; ``parse_records`` reads the messages out of a
chunk's uncompressed records with struct (about 5x cheaper than mcap's record objects);
``BUILDERS`` turns a deserialised message into its record (see ``recorder.read.reader``).
"""

from __future__ import annotations

import math
import struct
from collections.abc import Callable
from typing import Any, NamedTuple

from recorder import records as R

_OP_MESSAGE = 0x05
_RECORD = struct.Struct("<BQ")  # opcode, length
_MESSAGE = struct.Struct("<HIQQ")  # channel id, sequence, log time, publish time


class RawMessage(NamedTuple):
    """One message as stored: raw CDR bytes and the MCAP times and sequence."""

    topic: str
    typename: str
    log_time: int
    publish_time: int
    sequence: int
    data: bytes


#: the first bytes of every PNG file
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


def jpeg_size(data: bytes) -> tuple[int, int]:
    """(width, height) from a JPEG's SOF marker (or a PNG's IHDR: an imported PNG
    sequence); (0, 0) when it has none."""
    if data[:8] == PNG_SIGNATURE and len(data) >= 24:
        return int.from_bytes(data[16:20], "big"), int.from_bytes(data[20:24], "big")
    i, n = 2, len(data)
    while i + 9 < n:
        if data[i] != 0xFF:
            return 0, 0
        marker = data[i + 1]
        if marker in (0xD8, 0x01) or 0xD0 <= marker <= 0xD7 or marker == 0xFF:
            i += 1 if marker == 0xFF else 2
            continue
        length = (data[i + 2] << 8) | data[i + 3]
        if 0xC0 <= marker <= 0xCF and marker not in (0xC4, 0xC8, 0xCC):
            height = (data[i + 5] << 8) | data[i + 6]
            width = (data[i + 7] << 8) | data[i + 8]
            return width, height
        i += 2 + length
    return 0, 0


def rpy_from_quaternion(x: float, y: float, z: float, w: float) -> tuple[float, float, float]:
    """Inverse of ``recorder.convert.quaternion_from_rpy`` (Z-Y-X)."""
    roll = math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    pitch = math.asin(max(-1.0, min(1.0, 2.0 * (w * y - z * x))))
    yaw = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    return roll, pitch, yaw


def _ns(t: Any) -> int:
    return int(t.sec) * 1_000_000_000 + int(t.nanosec)


def _box(b: Any) -> R.BoxT:
    return (float(b.x), float(b.y), float(b.w), float(b.h))


def parse_records(
    raw: bytes, start: int, size: int, ids: set[int] | None, channels: dict[int, tuple[str, str]]
) -> list[RawMessage] | None:
    end = start + size
    if end > len(raw):
        return None
    out: list[RawMessage] = []
    pos = start
    unpack_record, unpack_message = _RECORD.unpack_from, _MESSAGE.unpack_from
    while pos < end:
        if pos + 9 > end:
            return None
        op, length = unpack_record(raw, pos)
        body = pos + 9
        pos = body + length
        if pos > end:
            return None
        if op != _OP_MESSAGE:
            continue  # schemas and channels inside a chunk: the summary has them all
        if length < 22:
            return None
        cid, seq, log_time, publish_time = unpack_message(raw, body)
        if ids is not None and cid not in ids:
            continue
        topic_type = channels.get(cid)
        if topic_type is None:
            continue
        out.append(
            RawMessage(
                topic_type[0], topic_type[1], log_time, publish_time, seq, raw[body + 22 : pos]
            )
        )
    return out


# -- message -> record (the inverse of recorder.convert) ------------------------------------
def _frame_jpeg(rec: Any, m: RawMessage, msg: Any) -> R.FrameRecord:
    data = msg.data.tobytes()
    w, h = jpeg_size(data)
    return R.FrameRecord(m.sequence, _ns(msg.header.stamp), str(msg.format), data, w, h)


def _frame_h264(rec: Any, m: RawMessage, msg: Any) -> R.FrameRecord:
    w, h = rec.video_size()
    return R.FrameRecord(m.sequence, _ns(msg.timestamp), str(msg.format), msg.data.tobytes(), w, h)


def _camera_info(rec: Any, m: RawMessage, msg: Any) -> R.CameraInfoRecord:
    return R.CameraInfoRecord(
        _ns(msg.header.stamp),
        int(msg.width),
        int(msg.height),
        tuple(float(v) for v in msg.k),
        tuple(float(v) for v in msg.d),
        str(msg.distortion_model),
    )


def _imu(rec: Any, m: RawMessage, msg: Any) -> R.ImuRecord:
    q, av = msg.orientation, msg.angular_velocity
    roll, pitch, yaw = rpy_from_quaternion(q.x, q.y, q.z, q.w)
    return R.ImuRecord(_ns(msg.header.stamp), roll, pitch, yaw, av.x, av.y, av.z, 0)


def _mavlink(rec: Any, m: RawMessage, msg: Any) -> R.MavlinkRecord:
    return R.MavlinkRecord(
        _ns(msg.header.stamp), bool(msg.outgoing), str(msg.msgname), msg.data.tobytes()
    )


def _track(rec: Any, m: RawMessage, msg: Any) -> R.TrackRecord:
    return R.TrackRecord(
        _ns(msg.header.stamp),
        int(msg.frame_seq),
        str(msg.tracker),
        bool(msg.tracker_ok),
        bool(msg.ok),
        str(msg.failure),
        _box(msg.box),
        _box(msg.raw_box),
        int(msg.update_ns),
    )


def _deviation(rec: Any, m: RawMessage, msg: Any) -> R.DeviationRecord:
    return R.DeviationRecord(
        _ns(msg.header.stamp),
        int(msg.frame_seq),
        _box(msg.ref_box),
        _box(msg.box),
        float(msg.dx),
        float(msg.dy),
        float(msg.ds),
        float(msg.yaw),
        float(msg.ref_yaw),
        float(msg.dyaw),
        _ns(msg.attitude_stamp),
    )


def _command(rec: Any, m: RawMessage, msg: Any) -> R.CommandRecord:
    def four(values: Any, kind: Callable[[Any], Any]) -> Any:
        return tuple(kind(v) for v in values)

    return R.CommandRecord(
        _ns(msg.header.stamp),
        int(msg.frame_seq),
        int(msg.x),
        int(msg.y),
        int(msg.z),
        int(msg.r),
        four(msg.p, float),
        four(msg.i, float),
        four(msg.saturated, bool),
        str(msg.state),
        bool(msg.neutral),
    )


def _event(rec: Any, m: RawMessage, msg: Any) -> R.EventRecord:
    return R.EventRecord(_ns(msg.header.stamp), str(msg.kind), int(msg.frame_seq), str(msg.detail))


def _truth(rec: Any, m: RawMessage, msg: Any) -> R.TruthRecord:
    return R.TruthRecord(
        _ns(msg.header.stamp),
        int(msg.frame_seq),
        float(msg.x),
        float(msg.y),
        float(msg.z),
        float(msg.roll),
        float(msg.pitch),
        float(msg.yaw),
        bool(msg.visible),
        _box(msg.box),
        str(msg.phase),
    )


BUILDERS: dict[str, Callable[[Any, RawMessage, Any], R.Record]] = {
    "sensor_msgs/msg/CompressedImage": _frame_jpeg,
    "foxglove_msgs/msg/CompressedVideo": _frame_h264,
    "sensor_msgs/msg/CameraInfo": _camera_info,
    "sensor_msgs/msg/Imu": _imu,
    "rovlock_msgs/msg/MavlinkFrame": _mavlink,
    "rovlock_msgs/msg/Track": _track,
    "rovlock_msgs/msg/Deviation": _deviation,
    "rovlock_msgs/msg/Command": _command,
    "rovlock_msgs/msg/Event": _event,
    "rovlock_msgs/msg/SimTruth": _truth,
}
