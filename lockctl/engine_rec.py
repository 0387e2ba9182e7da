"""One recording of the engine: the acquisition name, the session metadata, the writer.

A recording starts with a lock (``Engine.start_lock``) and ends with its stop, an e-stop,
a disk error or the engine's close.  Its metadata follows ``schema/session.schema.json``:
the acquisition, the tracker with its parameters and seeds, the gains, the vehicle with
the FS_* and JS_GAIN parameters read back from it, the video, the working size and the
simulator configuration.
"""

from __future__ import annotations

import json
import platform
from dataclasses import asdict, is_dataclass
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path
from typing import TYPE_CHECKING, Any

import cv2

from lockctl.errors import LockctlError
from lockctl.session import gains_dict
from lockctl.video import JPEG_QUALITY, RESIZE_METHOD, VideoFrame
from recorder.errors import RecorderError
from recorder.naming import next_free_path, parse_name
from recorder.records import Record
from recorder.typestore import SCHEMA_VERSION
from recorder.writer import SessionWriter

if TYPE_CHECKING:
    from lockctl.engine import Engine


class Recording:
    """A started SessionWriter and its path; ``finish`` returns an error text or ""."""

    def __init__(self, writer: SessionWriter) -> None:
        self.writer = writer
        self.path: Path = writer.path
        self.final: Path | None = None

    def submit(self, record: Record) -> bool:
        return self.writer.submit(record)

    def finish(self, timeout_s: float = 30.0) -> str:
        try:
            self.final = self.writer.finish(timeout=timeout_s)
        except RecorderError as exc:
            return str(exc)
        return ""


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


def vehicle_params(engine: Engine) -> dict[str, float]:
    """FS_* and JS_* as read back; JS_GAIN is the live pilot gain (ArduSub's PilotGain
    NAMED_VALUE_FLOAT) where the vehicle sent it, else JS_GAIN_DEFAULT."""
    params = dict(engine.params)
    gain = engine.link.pilot_gain if engine.link is not None else None
    if gain is None:
        gain = params.get("JS_GAIN_DEFAULT")
    if gain is not None:
        params["JS_GAIN"] = float(gain)
    return {k: float(v) for k, v in params.items()}


def session_metadata(engine: Engine, frame: VideoFrame, path: Path) -> dict[str, Any]:
    cfg, core = engine.config, engine.core
    acq = parse_name(path.name)
    tracker = core.tracker
    sim = engine.sim
    sim_cfg: Any = getattr(sim, "config", None)
    meta: dict[str, Any] = {
        "schema_version": SCHEMA_VERSION,
        "acquisition": {"name": path.name, "disturbance": acq.disturbance, "object": acq.object,
                        "tracker": acq.tracker, "repeat": acq.repeat},
        "object": {"code": cfg.object},
        "disturbance": {"kind": cfg.disturbance},
        "tracker": {
            "name": core.tracker_name,
            "params": _plain(getattr(tracker, "params", {}) or {}),
            "seeds": {k: int(v) for k, v in (getattr(tracker, "seeds", {}) or {}).items()},
            "failure": core.failure_config.to_dict(),
        },
        "gains": gains_dict(cfg.gains),
        "control": {**_plain(core.controller.settings()), "max_dt_s": 0.5,
                    "manual_control_hz": 25.0, "command_ttl_s": 0.5, "video_stall_s": 0.5,
                    "link_lost_s": 2.0},
        "software": software(),
        "vehicle": {
            "url": "sim" if cfg.vehicle == "sim" else cfg.vehicle,
            "sysid": 255,
            "autopilot": "ArduSub (rovlock simulator)" if sim is not None else "ArduSub",
            "signing": cfg.signing_key is not None,
            "params": vehicle_params(engine),
        },
        "video": {"source": getattr(engine.source, "describe", str(cfg.video)),
                  "format": frame.fmt, "width": int(frame.width), "height": int(frame.height)},
        "working_size": (
            {"width": int(cfg.work_size[0]), "height": int(cfg.work_size[1]),
             "interpolation": RESIZE_METHOD} if cfg.work_size else None
        ),
        "simulator": (
            _plain(asdict(sim_cfg))
            if is_dataclass(sim_cfg) and not isinstance(sim_cfg, type) else None
        ),
        "started_ns": int(engine._clock()),
        "host": platform.node(),
    }  # fmt: skip
    if frame.fmt == "jpeg":
        meta["video"]["jpeg_quality"] = JPEG_QUALITY
    describe = getattr(engine.source, "metadata", None)
    if describe is not None:  # the receive path: jitter window, damage policy, counters
        meta["video"].update(_plain(describe()))
    if sim is not None and meta["simulator"] is None:
        meta["simulator"] = {"seed": int(cfg.seed)}
    return meta


def config_text(engine: Engine) -> str:
    """The engine configuration as TOML-like text (the writer's config attachment)."""
    cfg = engine.config
    lines = ["# rovlock lock session configuration"]
    for key in ("vehicle", "video", "out_dir", "tracker", "object", "disturbance", "seed",
                "work_size", "signing_key"):  # fmt: skip
        value = getattr(cfg, key)
        lines.append(f"{key} = {json.dumps(value if not isinstance(value, Path) else str(value))}")
    lines.append("[gains]")
    for ax, g in gains_dict(cfg.gains).items():
        lines.append(f"{ax} = {{ kp = {g['kp']!r}, ki = {g['ki']!r} }}")
    return "\n".join(lines) + "\n"


def open_recording(engine: Engine, frame: VideoFrame) -> Recording:
    """Name the file by the scheme (next free repeat) and open its writer."""
    cfg = engine.config
    try:
        path = next_free_path(cfg.out_dir, cfg.disturbance, cfg.object, cfg.tracker,
                              allow_truth=engine.sim is not None)  # fmt: skip
        writer = SessionWriter(path, metadata=session_metadata(engine, frame, path),
                               config_text=config_text(engine))  # fmt: skip
        writer.open()
    except RecorderError as exc:
        raise LockctlError(str(exc)) from None
    return Recording(writer)


def _plain(value: Any) -> Any:
    """JSON-safe copy (numpy scalars, tuples, paths)."""
    return json.loads(json.dumps(value, default=lambda v: v.item() if hasattr(v, "item")
                                 else str(v)))  # fmt: skip
