"""Session metadata (``schema/session.schema.json``) and the config attachment's text: one
builder for the live engine (``lockctl.engine``) and the closed-loop bench
(``replay.bench.closed_loop``), so both describe their recordings with the same keys.

Every key is written by both; what a kind of session does not have is ``None`` (the bench
has no link to time out, the live camera states no frame rate, a live session has no
``bench`` cost model).  The safety timings (:class:`SafetyTimings`) are read from the
objects that enforce them, never written as numbers here.
"""

from __future__ import annotations

import json
import platform
from collections.abc import Mapping
from dataclasses import asdict, dataclass, field, is_dataclass
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path
from typing import TYPE_CHECKING, Any, NamedTuple

import cv2

from lockctl.core.control import Gains
from lockctl.core.tracking import RESIZE_METHOD
from lockctl.video.frames import JPEG_QUALITY
from recorder.naming import parse_name
from recorder.typestore import SCHEMA_VERSION

if TYPE_CHECKING:
    from lockctl.core.lock_core import LockCore
    from lockctl.trackers.protocol import Tracker

SYSID = 255  # the ground station's MAVLink system id (VehicleLink's default)


class SafetyTimings(NamedTuple):
    """The timings in force for a session (s, Hz); None where nothing enforces one."""

    max_dt_s: float  # the PI step is clamped to this (lockctl.core.lock_core.MAX_DT_S)
    manual_control_hz: float  # MANUAL_CONTROL rate (the link's, or the bench's frame rate)
    command_ttl_s: float | None  # the link sends neutral when not refreshed for this
    video_stall_s: float | None  # the watchdog fails the lock after this without a frame
    link_lost_s: float | None  # the link is lost after this without a heartbeat


@dataclass(frozen=True)
class VehicleInfo:
    url: str  # "sim" or the pymavlink URL
    autopilot: str
    mode: str | None  # the flight mode when the recording started
    signing: bool = False
    params: Mapping[str, float] = field(default_factory=dict)  # FS_*, JS_* as read back
    preflight: Mapping[str, Any] | None = None  # the checklist when the recording started


@dataclass(frozen=True)
class VideoInfo:
    source: str
    format: str  # "h264" | "jpeg"
    width: int
    height: int
    fps: float | None = None  # None: the source does not state one
    # RTP: the jitter window, the damage policy and the counters (lockctl.video.rtp_source)
    receive: Mapping[str, Any] | None = None


@dataclass(frozen=True)
class SessionInfo:
    """What a recording's metadata says, from both kinds of session."""

    path: Path  # the recording's file name gives the acquisition
    object: str
    disturbance: str
    severity: float | None  # of the simulator's disturbances (None: a real pool)
    core: LockCore  # the tracker as created, the failure thresholds, the controller
    gains: Gains
    timings: SafetyTimings
    vehicle: VehicleInfo
    video: VideoInfo
    started_ns: int
    host: str
    working_size: tuple[int, int] | None = None
    simulator: Any = None  # a SimConfig (dataclass) or None for a real vehicle
    bench: Mapping[str, Any] | None = None  # the bench's cost model, None live
    # the tracker described, when not the core's own (metadata written before the lock)
    tracker: Tracker | None = None


def _version(dist: str) -> str:
    try:
        return version(dist)
    except PackageNotFoundError:
        return "unknown"


def software() -> dict[str, Any]:
    return {
        "rovlock": _version("rovlock"),
        "opencv": cv2.__version__,
        "python": platform.python_version(),
        "numpy": _version("numpy"),
        "mcap": _version("mcap"),
        "rosbags": _version("rosbags"),
        "pymavlink": _version("pymavlink"),
        "av": _version("av"),
        "platform": f"{platform.system()} {platform.machine()}",
        "cv2_num_threads": int(cv2.getNumThreads()),
    }


def json_safe(value: Any) -> Any:
    """JSON-safe copy (numpy scalars, tuples, paths)."""
    return json.loads(
        json.dumps(value, default=lambda v: v.item() if hasattr(v, "item") else str(v))
    )


def vehicle_params(params: Mapping[str, float], pilot_gain: float | None) -> dict[str, float]:
    """FS_* and JS_* as read back; JS_GAIN is the live pilot gain (ArduSub's PilotGain
    NAMED_VALUE_FLOAT) where the vehicle sent it, else JS_GAIN_DEFAULT."""
    out = {k: float(v) for k, v in params.items()}
    gain = pilot_gain if pilot_gain is not None else out.get("JS_GAIN_DEFAULT")
    if gain is not None:
        out["JS_GAIN"] = float(gain)
    return out


def _tracker(core: LockCore, tracker: Tracker | None = None) -> dict[str, Any]:
    tracker = tracker if tracker is not None else core.tracker
    return {
        "name": core.tracker_name,
        "factory": str(getattr(tracker, "factory", "") or ""),
        "params": json_safe(getattr(tracker, "params", {}) or {}),
        "seeds": {k: int(v) for k, v in (getattr(tracker, "seeds", {}) or {}).items()},
        "failure": core.failure_config.to_dict(),
        # an update later than this is the frame's failure "timeout"; where it runs
        "deadline_s": float(core.deadline_s),
        "isolation": core.run.isolation if core.run is not None else None,
        "policy": core.policy,
        **_provenance(tracker),
    }


def _provenance(tracker: Any) -> dict[str, Any]:
    """A plugin's spec, kind, distribution and version (lockctl.trackers.registry)."""
    source = getattr(tracker, "source", None)
    return source.provenance() if source is not None else {}


def session_metadata(info: SessionInfo) -> dict[str, Any]:
    acq = parse_name(info.path.name)
    v, vid, ws, sim = info.vehicle, info.video, info.working_size, info.simulator
    return {
        "schema_version": SCHEMA_VERSION,
        "acquisition": {
            "name": info.path.name,
            "disturbance": acq.disturbance,
            "object": acq.object,
            "tracker": acq.tracker,
            "repeat": acq.repeat,
        },
        "object": {"code": info.object},
        "disturbance": {"kind": info.disturbance, "severity": info.severity},
        "tracker": _tracker(info.core, info.tracker),
        "gains": info.gains.to_dict(),
        "control": {**json_safe(info.core.controller.settings()), **info.timings._asdict()},
        "software": software(),
        "vehicle": {
            "url": v.url,
            "sysid": SYSID,
            "autopilot": v.autopilot,
            "mode": v.mode,
            "signing": v.signing,
            "params": dict(v.params),
            "preflight": dict(v.preflight) if v.preflight is not None else None,
        },
        "video": {
            "source": vid.source,
            "format": vid.format,
            "width": int(vid.width),
            "height": int(vid.height),
            "fps": vid.fps,
            "jpeg_quality": JPEG_QUALITY if vid.format == "jpeg" else None,
            **(json_safe(dict(vid.receive)) if vid.receive else {}),
        },
        "working_size": (
            {"width": int(ws[0]), "height": int(ws[1]), "interpolation": RESIZE_METHOD}
            if ws
            else None
        ),
        "simulator": (
            json_safe(asdict(sim)) if is_dataclass(sim) and not isinstance(sim, type) else None
        ),
        "started_ns": int(info.started_ns),
        "host": info.host,
        "bench": dict(info.bench) if info.bench is not None else None,
    }


def config_text(title: str, fields: Mapping[str, Any], gains: Gains) -> str:
    """A session's configuration as TOML-like text (the writer's config attachment)."""
    lines = [f"# {title}"]
    for key, value in fields.items():
        lines.append(f"{key} = {json.dumps(value if not isinstance(value, Path) else str(value))}")
    lines.append("[gains]")
    for ax, g in gains.to_dict().items():
        lines.append(f"{ax} = {{ kp = {g['kp']!r}, ki = {g['ki']!r} }}")
    return "\n".join(lines) + "\n"
