"""Records -> ROS 2 messages (rosbags objects) -> CDR, one call per record.

``Converter.messages(record)`` returns ``(topic, typename, cdr_bytes, publish_time)``
tuples (a DeviationRecord gives two: ``/lock/deviation`` and ``/lock/annotations``).
Header stamps and ``publish_time`` are the record's ``stamp_ns`` (the frame's stamp
for per-frame records), so Foxglove lays the annotations over the image they
belong to and joins on stamp or ``frame_seq`` are exact.

Conventions written here:
- frame ids: ``camera`` for the image, camera info and annotations, ``base_link_frd``
  for the IMU (body forward-right-down; orientation relative to local NED, as MAVLink
  ATTITUDE gives it; ``header.frame_id`` says so by REP 105's ``_frd`` suffix);
- Imu covariances: 0 for orientation and angular velocity (known, covariance unknown,
  REP 145); linear acceleration is not provided, so its covariance[0] is -1;
- annotations: reference box red, tracked box blue, LINE_LOOP of 4 corners, thickness 2.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np

from recorder import records as R
from recorder.typestore import TOPIC_TYPES, get_typestore, msgdef

CAMERA_FRAME = "camera"
IMU_FRAME = "base_link_frd"
RED = (1.0, 0.0, 0.0, 1.0)
BLUE = (0.0, 0.0, 1.0, 1.0)
BOX_THICKNESS = 2.0

#: offered_qos_profiles as rosbag2 (Humble) writes it for a reliable, volatile publisher
QOS_RELIABLE = """- history: 3
  depth: 0
  reliability: 1
  durability: 2
  deadline:
    sec: 2147483647
    nsec: 4294967295
  lifespan:
    sec: 2147483647
    nsec: 4294967295
  liveliness: 1
  liveliness_lease_duration:
    sec: 2147483647
    nsec: 4294967295
  avoid_ros_namespace_conventions: false"""

Message = tuple[str, str, Any, int]


def quaternion_from_rpy(roll: float, pitch: float, yaw: float) -> tuple[float, float, float, float]:
    """(x, y, z, w) of the intrinsic Z-Y-X (yaw, pitch, roll) rotation."""
    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
    cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
    return (
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
        cr * cp * cy + sr * sp * sy,
    )


class Converter:
    """Builds and serialises the messages of each record type (used by the writer thread)."""

    def __init__(self, typestore: Any = None) -> None:
        self.typestore = typestore or get_typestore()
        t = self.typestore.types
        self._serialize = self.typestore.serialize_cdr
        self._Time = t["builtin_interfaces/msg/Time"]
        self._Header = t["std_msgs/msg/Header"]
        self._CompressedImage = t["sensor_msgs/msg/CompressedImage"]
        self._CompressedVideo = t["foxglove_msgs/msg/CompressedVideo"]
        self._CameraInfo = t["sensor_msgs/msg/CameraInfo"]
        self._RegionOfInterest = t["sensor_msgs/msg/RegionOfInterest"]
        self._Imu = t["sensor_msgs/msg/Imu"]
        self._Quaternion = t["geometry_msgs/msg/Quaternion"]
        self._Vector3 = t["geometry_msgs/msg/Vector3"]
        self._Box = t["rovlock_msgs/msg/Box"]
        self._Track = t["rovlock_msgs/msg/Track"]
        self._Deviation = t["rovlock_msgs/msg/Deviation"]
        self._Command = t["rovlock_msgs/msg/Command"]
        self._Event = t["rovlock_msgs/msg/Event"]
        self._MavlinkFrame = t["rovlock_msgs/msg/MavlinkFrame"]
        self._SimTruth = t["rovlock_msgs/msg/SimTruth"]
        self._ImageAnnotations = t["foxglove_msgs/msg/ImageAnnotations"]
        self._PointsAnnotation = t["foxglove_msgs/msg/PointsAnnotation"]
        self._Point2 = t["foxglove_msgs/msg/Point2"]
        self._Color = t["foxglove_msgs/msg/Color"]
        self._red = self._Color(*RED)
        self._blue = self._Color(*BLUE)
        self._transparent = self._Color(0.0, 0.0, 0.0, 0.0)
        self._identity = np.array([1.0, 0, 0, 0, 1.0, 0, 0, 0, 1.0])
        self._zeros9 = np.zeros(9)
        self._no_accel = np.array([-1.0, 0, 0, 0, 0, 0, 0, 0, 0])
        self._builders: dict[type, Callable[[Any], list[Message]]] = {
            R.FrameRecord: self._frame,
            R.CameraInfoRecord: self._camera_info,
            R.ImuRecord: self._imu,
            R.MavlinkRecord: self._mavlink,
            R.TrackRecord: self._track,
            R.DeviationRecord: self._deviation,
            R.CommandRecord: self._command,
            R.EventRecord: self._event,
            R.TruthRecord: self._truth,
        }

    # -- the writer's interface ----------------------------------------------------------
    def messages(self, record: Any) -> list[Message]:
        builder = self._builders.get(type(record))
        if builder is None:
            msg = f"cannot record a {type(record).__name__}: not a recorder.records type"
            raise TypeError(msg)
        return builder(record)

    def schema_text(self, typename: str) -> str:
        return msgdef(typename)

    def qos(self, topic: str) -> str:
        return QOS_RELIABLE

    # -- helpers -------------------------------------------------------------------------
    def _time(self, ns: int) -> Any:
        return self._Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)

    def _header(self, ns: int, frame_id: str = "") -> Any:
        return self._Header(stamp=self._time(ns), frame_id=frame_id)

    def _box(self, box: R.BoxT) -> Any:
        x, y, w, h = box
        return self._Box(x=float(x), y=float(y), w=float(w), h=float(h))

    def _one(self, topic: str, msg: Any, stamp: int) -> list[Message]:
        typename = TOPIC_TYPES[topic]
        return [(topic, typename, self._serialize(msg, typename), stamp)]

    # -- per record type -----------------------------------------------------------------
    def _frame(self, r: R.FrameRecord) -> list[Message]:
        data = np.frombuffer(r.data, dtype=np.uint8)
        if r.fmt in ("jpeg", "png"):  # png: an imported PNG sequence, bytes as they are
            msg = self._CompressedImage(
                header=self._header(r.stamp_ns, CAMERA_FRAME), format=r.fmt, data=data
            )
            return self._one("/camera/image/compressed", msg, r.stamp_ns)
        if r.fmt == "h264":
            msg = self._CompressedVideo(
                timestamp=self._time(r.stamp_ns), frame_id=CAMERA_FRAME, data=data, format="h264"
            )
            return self._one("/camera/video", msg, r.stamp_ns)
        msg = f"frame {r.seq}: unknown format {r.fmt!r} (jpeg, png or h264)"
        raise ValueError(msg)

    def _camera_info(self, r: R.CameraInfoRecord) -> list[Message]:
        k = np.asarray(r.k, dtype=np.float64)
        p = np.array([k[0], k[1], k[2], 0.0, k[3], k[4], k[5], 0.0, k[6], k[7], k[8], 0.0])
        msg = self._CameraInfo(
            header=self._header(r.stamp_ns, CAMERA_FRAME),
            height=r.height,
            width=r.width,
            distortion_model=r.distortion_model,
            d=np.asarray(r.d, dtype=np.float64),
            k=k,
            r=self._identity,
            p=p,
            binning_x=0,
            binning_y=0,
            roi=self._RegionOfInterest(x_offset=0, y_offset=0, height=0, width=0, do_rectify=False),
        )
        return self._one("/camera/camera_info", msg, r.stamp_ns)

    def _imu(self, r: R.ImuRecord) -> list[Message]:
        qx, qy, qz, qw = quaternion_from_rpy(r.roll, r.pitch, r.yaw)
        msg = self._Imu(
            header=self._header(r.stamp_ns, IMU_FRAME),
            orientation=self._Quaternion(x=qx, y=qy, z=qz, w=qw),
            orientation_covariance=self._zeros9,
            angular_velocity=self._Vector3(x=r.rollspeed, y=r.pitchspeed, z=r.yawspeed),
            angular_velocity_covariance=self._zeros9,
            linear_acceleration=self._Vector3(x=0.0, y=0.0, z=0.0),
            linear_acceleration_covariance=self._no_accel,
        )
        return self._one("/vehicle/imu", msg, r.stamp_ns)

    def _mavlink(self, r: R.MavlinkRecord) -> list[Message]:
        msg = self._MavlinkFrame(
            header=self._header(r.stamp_ns),
            outgoing=bool(r.outgoing),
            msgname=r.msgname,
            data=np.frombuffer(r.data, dtype=np.uint8),
        )
        return self._one("/vehicle/mavlink", msg, r.stamp_ns)

    def _track(self, r: R.TrackRecord) -> list[Message]:
        msg = self._Track(
            header=self._header(r.stamp_ns, CAMERA_FRAME),
            frame_seq=r.frame_seq,
            tracker=r.tracker,
            tracker_ok=bool(r.tracker_ok),
            ok=bool(r.ok),
            failure=r.failure,
            box=self._box(r.box),
            raw_box=self._box(r.raw_box),
            update_ns=max(0, int(r.update_ns)),
        )
        return self._one("/lock/track", msg, r.stamp_ns)

    def _deviation(self, r: R.DeviationRecord) -> list[Message]:
        msg = self._Deviation(
            header=self._header(r.stamp_ns, CAMERA_FRAME),
            frame_seq=r.frame_seq,
            ref_box=self._box(r.ref_box),
            box=self._box(r.box),
            dx=float(r.dx),
            dy=float(r.dy),
            ds=float(r.ds),
            yaw=float(r.yaw),
            ref_yaw=float(r.ref_yaw),
            dyaw=float(r.dyaw),
            attitude_stamp=self._time(r.attitude_stamp_ns),
        )
        stamp = self._time(r.stamp_ns)
        annotations = self._ImageAnnotations(
            circles=[],
            points=[self._loop(stamp, r.ref_box, self._red), self._loop(stamp, r.box, self._blue)],
            texts=[],
        )
        ts = self._serialize
        return [
            (
                "/lock/deviation",
                "rovlock_msgs/msg/Deviation",
                ts(msg, self._Deviation.__msgtype__),
                r.stamp_ns,
            ),
            (
                "/lock/annotations",
                "foxglove_msgs/msg/ImageAnnotations",
                ts(annotations, self._ImageAnnotations.__msgtype__),
                r.stamp_ns,
            ),
        ]

    def _loop(self, stamp: Any, box: R.BoxT, color: Any) -> Any:
        x, y, w, h = (float(v) for v in box)
        P = self._Point2
        return self._PointsAnnotation(
            timestamp=stamp,
            type=2,  # LINE_LOOP
            points=[P(x=x, y=y), P(x=x + w, y=y), P(x=x + w, y=y + h), P(x=x, y=y + h)],
            outline_color=color,
            outline_colors=[],
            fill_color=self._transparent,
            thickness=BOX_THICKNESS,
        )

    def _command(self, r: R.CommandRecord) -> list[Message]:
        msg = self._Command(
            header=self._header(r.stamp_ns),
            frame_seq=r.frame_seq,
            x=r.x,
            y=r.y,
            z=r.z,
            r=r.r,
            p=np.asarray(r.p, dtype=np.float64),
            i=np.asarray(r.i, dtype=np.float64),
            saturated=np.asarray(r.saturated, dtype=np.bool_),
            state=r.state,
            neutral=bool(r.neutral),
        )
        return self._one("/lock/command", msg, r.stamp_ns)

    def _event(self, r: R.EventRecord) -> list[Message]:
        msg = self._Event(
            header=self._header(r.stamp_ns), kind=r.kind, frame_seq=r.frame_seq, detail=r.detail
        )
        return self._one("/lock/event", msg, r.stamp_ns)

    def _truth(self, r: R.TruthRecord) -> list[Message]:
        msg = self._SimTruth(
            header=self._header(r.stamp_ns),
            frame_seq=r.frame_seq,
            x=float(r.x),
            y=float(r.y),
            z=float(r.z),
            roll=float(r.roll),
            pitch=float(r.pitch),
            yaw=float(r.yaw),
            visible=bool(r.visible),
            box=self._box(r.box),
            phase=r.phase,
        )
        return self._one("/sim/truth", msg, r.stamp_ns)
