"""Session metadata (``schema/session.schema.json``) and the config attachment's text.

The live engine builds its recordings' metadata here (``lockctl.engine``).
"""

from __future__ import annotations

import json
import platform
from dataclasses import asdict, is_dataclass
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path
from typing import TYPE_CHECKING, Any

import cv2

from lockctl.video import JPEG_QUALITY, RESIZE_METHOD, VideoFrame
from recorder.naming import parse_name
from recorder.typestore import SCHEMA_VERSION

if TYPE_CHECKING:
    from lockctl.engine.config import EngineConfig
    from lockctl.session import LockCore


def _version(dist: str) -> str:
    try:
        return version(dist)
    except PackageNotFoundError:
        return "unknown"


def software() -> dict[str, Any]:
    return {
        "rovlock": _version("rovlock"), "opencv": cv2.__version__,
        "python": platform.python_version(), "numpy": _version("numpy"),
        "mcap": _version("mcap"), "rosbags": _version("rosbags"),
        "pymavlink": _version("pymavlink"), "av": _version("av"),
        "platform": f"{platform.system()} {platform.machine()}",
        "cv2_num_threads": int(cv2.getNumThreads()),
    }  # fmt: skip


def json_safe(value: Any) -> Any:
    """JSON-safe copy (numpy scalars, tuples, paths)."""
    return json.loads(json.dumps(value, default=lambda v: v.item() if hasattr(v, "item")
                                 else str(v)))  # fmt: skip


def vehicle_params(params: dict[str, float], pilot_gain: float | None) -> dict[str, float]:
    """FS_* and JS_* as read back; JS_GAIN is the live pilot gain (ArduSub's PilotGain
    NAMED_VALUE_FLOAT) where the vehicle sent it, else JS_GAIN_DEFAULT."""
    out = {k: float(v) for k, v in params.items()}
    gain = pilot_gain if pilot_gain is not None else out.get("JS_GAIN_DEFAULT")
    if gain is not None:
        out["JS_GAIN"] = float(gain)
    return out


def live_metadata(cfg: EngineConfig, core: LockCore, *, path: Path, frame: VideoFrame,
                  video_source: str, vehicle_params: dict[str, float], sim_config: Any,
                  started_ns: int, preflight: dict[str, Any] | None = None,
                  video_receive: dict[str, Any] | None = None) -> dict[str, Any]:  # fmt: skip
    acq = parse_name(path.name)
    tracker = core.tracker
    meta: dict[str, Any] = {
        "schema_version": SCHEMA_VERSION,
        "acquisition": {"name": path.name, "disturbance": acq.disturbance, "object": acq.object,
                        "tracker": acq.tracker, "repeat": acq.repeat},
        "object": {"code": cfg.object},
        "disturbance": {"kind": cfg.disturbance},
        "tracker": {
            "name": core.tracker_name,
            "params": json_safe(getattr(tracker, "params", {}) or {}),
            "seeds": {k: int(v) for k, v in (getattr(tracker, "seeds", {}) or {}).items()},
            "failure": core.failure_config.to_dict(),
            **_provenance(tracker),
        },
        "gains": cfg.gains.to_dict(),
        "control": {**json_safe(core.controller.settings()), "max_dt_s": 0.5,
                    "manual_control_hz": 25.0, "command_ttl_s": 0.5, "video_stall_s": 0.5,
                    "link_lost_s": 2.0},
        "software": software(),
        "vehicle": {
            "url": "sim" if cfg.vehicle == "sim" else cfg.vehicle,
            "sysid": 255,
            "autopilot": "ArduSub (rovlock simulator)" if cfg.vehicle == "sim" else "ArduSub",
            "signing": cfg.signing_key is not None,
            "params": vehicle_params,
            "preflight": preflight,  # the checklist when the recording started
        },
        "video": {"source": video_source,
                  "format": frame.fmt, "width": int(frame.width), "height": int(frame.height)},
        "working_size": (
            {"width": int(cfg.work_size[0]), "height": int(cfg.work_size[1]),
             "interpolation": RESIZE_METHOD} if cfg.work_size else None
        ),
        "simulator": (
            json_safe(asdict(sim_config))
            if is_dataclass(sim_config) and not isinstance(sim_config, type) else None
        ),
        "started_ns": int(started_ns),
        "host": platform.node(),
    }  # fmt: skip
    if frame.fmt == "jpeg":
        meta["video"]["jpeg_quality"] = JPEG_QUALITY
    if video_receive:  # the receive path: jitter window, damage policy, counters
        meta["video"].update(json_safe(video_receive))
    if cfg.vehicle == "sim" and meta["simulator"] is None:
        meta["simulator"] = {"seed": int(cfg.seed)}
    return meta


def _provenance(tracker: Any) -> dict[str, Any]:
    """A plugin's spec, kind, distribution and version (lockctl.tracker_registry)."""
    source = getattr(tracker, "source", None)
    return source.provenance() if source is not None else {}


def config_text(cfg: EngineConfig) -> str:
    """The engine configuration as TOML-like text (the writer's config attachment)."""
    lines = ["# rovlock lock session configuration"]
    for key in ("vehicle", "video", "out_dir", "tracker", "object", "disturbance", "seed",
                "work_size", "signing_key"):  # fmt: skip
        value = getattr(cfg, key)
        lines.append(f"{key} = {json.dumps(value if not isinstance(value, Path) else str(value))}")
    lines.append("[gains]")
    for ax, g in cfg.gains.to_dict().items():
        lines.append(f"{ax} = {{ kp = {g['kp']!r}, ki = {g['ki']!r} }}")
    return "\n".join(lines) + "\n"
