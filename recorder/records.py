"""Plain records handed to the session writer (the recorder's input contract).

The control loop builds these cheap immutable tuples and hands them to
``SessionWriter.submit``; the writer thread turns them into ROS 2 messages,
serialises CDR and writes MCAP, so no serialisation cost lands on the
control loop.  All stamps are integer nanoseconds.  ``stamp_ns`` is the
frame's stamp for every per-frame record (joins on ``frame_seq`` are exact).
Boxes are ``(x, y, w, h)`` float tuples in camera pixels of the recorded
frame.  recorder imports nothing from lockctl, hence plain tuples.
"""

from __future__ import annotations

from typing import NamedTuple

BoxT = tuple[float, float, float, float]


class FrameRecord(NamedTuple):
    """One camera frame exactly as recorded (the tracker sees its decode).

    ``fmt`` is ``"jpeg"`` (-> /camera/image/compressed, sensor_msgs/CompressedImage)
    or ``"h264"`` (-> /camera/video, foxglove_msgs/CompressedVideo, Annex B,
    one frame per message).
    """

    seq: int
    stamp_ns: int
    fmt: str
    data: bytes
    width: int
    height: int


class CameraInfoRecord(NamedTuple):
    stamp_ns: int
    width: int
    height: int
    k: tuple[float, ...]  # 9 values, row-major
    d: tuple[float, ...] = ()  # plumb_bob distortion, may be empty
    distortion_model: str = "plumb_bob"


class ImuRecord(NamedTuple):
    """From MAVLink ATTITUDE: angles in rad (NED, yaw clockwise from north), rates rad/s."""

    stamp_ns: int
    roll: float
    pitch: float
    yaw: float
    rollspeed: float
    pitchspeed: float
    yawspeed: float
    time_boot_ms: int = 0


class MavlinkRecord(NamedTuple):
    """A raw MAVLink frame, in (from the vehicle) or out (sent by rovlock)."""

    stamp_ns: int
    outgoing: bool
    msgname: str
    data: bytes


class TrackRecord(NamedTuple):
    """Tracker output for one processed frame."""

    stamp_ns: int
    frame_seq: int
    tracker: str
    tracker_ok: bool  # the tracker's own flag
    ok: bool  # after failure detection
    failure: str  # "" when ok, else the reason (e.g. "tracker", "outside", "shrink")
    box: BoxT  # the box used (last good box when the tracker failed)
    raw_box: BoxT  # what the tracker returned
    update_ns: int  # the tracker update's time: measured live, its charged cost in the bench


class DeviationRecord(NamedTuple):
    stamp_ns: int
    frame_seq: int
    ref_box: BoxT
    box: BoxT
    dx: float
    dy: float
    ds: float
    yaw: float
    ref_yaw: float
    dyaw: float
    attitude_stamp_ns: int  # stamp of the ATTITUDE the controller used


class CommandRecord(NamedTuple):
    """MANUAL_CONTROL values sent, with the PI terms per axis (x surge, y sway, z heave, r yaw)."""

    stamp_ns: int
    frame_seq: int
    x: int
    y: int
    z: int
    r: int
    p: tuple[float, float, float, float]  # P term per axis x, y, z, r
    i: tuple[float, float, float, float]  # I term per axis x, y, z, r
    saturated: tuple[bool, bool, bool, bool]
    state: str  # idle | locked | lost | stopped
    neutral: bool


class EventRecord(NamedTuple):
    """kind: lock_start, lock_stop, track_lost, track_coast, track_resume, link_lost,
    link_restored, video_stalled, estop, gains_changed, tracker_changed, mark, arm, disarm,
    mode, drop, disk_error, info.  ``detail`` is a JSON object (as text) with the kind's
    fields, e.g. the ROI, tracker name, parameters and seeds for lock_start."""

    stamp_ns: int
    kind: str
    frame_seq: int  # -1 when not tied to a frame
    detail: str = "{}"


class TruthRecord(NamedTuple):
    """Simulator ground truth at a frame: pose in the pool frame (m, rad, NED-like:
    x north/forward, y east/right, z down), the target's true projected box."""

    stamp_ns: int
    frame_seq: int
    x: float
    y: float
    z: float
    roll: float
    pitch: float
    yaw: float
    visible: bool
    box: BoxT
    phase: str  # disturbance phase, "" when none (e.g. "yaw+", "surge-")


Record = (
    FrameRecord
    | CameraInfoRecord
    | ImuRecord
    | MavlinkRecord
    | TrackRecord
    | DeviationRecord
    | CommandRecord
    | EventRecord
    | TruthRecord
)
