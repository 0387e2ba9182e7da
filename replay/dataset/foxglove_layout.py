"""The Foxglove layout a published dataset ships (``foxglove-layout.json``).

Opened in Foxglove (Layouts > Import from file) beside any recording of the dataset, it
shows what the paper's figures show: the camera with ``/lock/annotations`` drawn on it
(the reference box red, the tracked box blue), plots of dX, dY, dS and dYaw and of the
four MANUAL_CONTROL values sent, the events, and on simulator recordings the true pose.

The file is in the form the Foxglove app exports and imports (``configById``, ``layout``
as a binary split tree, ``globalVariables``, ``userNodes``, ``playbackConfig``).  Each
panel's ``config`` is what Foxglove's own layout types (``foxglove.layouts`` of the
foxglove-sdk package) serialise for the same settings; the tests build the configs with
that package and compare.
"""

from __future__ import annotations

import json
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from replay.source import CAMERA_TOPICS

LAYOUT_FILE = "foxglove-layout.json"

DEVIATION_SERIES = (
    ("/lock/deviation.dx", "dX (px)"),
    ("/lock/deviation.dy", "dY (px)"),
    ("/lock/deviation.ds", "dS (px)"),
)
YAW_SERIES = (("/lock/deviation.dyaw", "dYaw (rad)"),)
COMMAND_SERIES = (
    ("/lock/command.x", "x surge"),
    ("/lock/command.y", "y sway"),
    ("/lock/command.z", "z heave (500 neutral)"),
    ("/lock/command.r", "r yaw"),
)
TRUTH_SERIES = (
    ("/sim/truth.x", "true x (m)"),
    ("/sim/truth.y", "true y (m)"),
    ("/sim/truth.z", "true z (m)"),
    ("/sim/truth.yaw", "true yaw (rad)"),
)


def image_config(camera_topic: str) -> dict[str, Any]:
    """The Image panel: the camera with the lock's annotations drawn on it."""
    return {
        "imageMode": {
            "imageTopic": camera_topic,
            "calibrationTopic": "/camera/camera_info",
            "annotations": {"/lock/annotations": {"visible": True}},
        }
    }


def plot_config(series: tuple[tuple[str, str], ...]) -> dict[str, Any]:
    """A Plot panel of message fields over the recording's log time."""
    return {
        "paths": [
            {"value": value, "label": label, "enabled": True, "timestampMethod": "receiveTime"}
            for value, label in series
        ],
        "showLegend": True,
        "legendDisplay": "floating",
        "isSynced": True,
        "xAxisVal": "timestamp",
    }


def table_config(topic: str) -> dict[str, Any]:
    """A Table panel of every message on a topic (the events)."""
    return {"topicPath": topic}


def _split(first: Any, second: Any, direction: str, percent: float) -> dict[str, Any]:
    return {"first": first, "second": second, "direction": direction, "splitPercentage": percent}


def build_layout(camera_topics: set[str], *, simulator: bool) -> dict[str, Any]:
    """The layout for recordings with these camera topics (``simulator``: show the truth).

    With both kinds of camera in a dataset, the H.264 one gets the main Image panel and
    the JPEG one a second Image panel, so every recording of the dataset shows a picture.
    """
    # H.264 first: the topic a BlueOS camera records
    present = [t for t in CAMERA_TOPICS if t in camera_topics]
    cameras = sorted(present, key=lambda t: "video" not in t)
    cameras = cameras or ["/camera/image/compressed"]
    panels: dict[str, dict[str, Any]] = {}
    image_ids = []
    for i, topic in enumerate(cameras):
        pid = f"Image!camera{i}"
        panels[pid] = {**image_config(topic), "title": f"camera {topic}"}
        image_ids.append(pid)
    panels["Plot!deviation"] = {**plot_config(DEVIATION_SERIES), "title": "dX, dY, dS (px)"}
    panels["Plot!yaw"] = {**plot_config(YAW_SERIES), "title": "dYaw (rad)"}
    panels["Plot!command"] = {**plot_config(COMMAND_SERIES), "title": "MANUAL_CONTROL sent"}
    panels["Table!events"] = {**table_config("/lock/event"), "title": "events"}
    camera: Any = image_ids[0]
    if len(image_ids) > 1:
        camera = _split(image_ids[0], image_ids[1], "column", 50)
    plots: Any = _split(
        "Plot!deviation", _split("Plot!yaw", "Plot!command", "column", 40), "column", 40
    )
    if simulator:
        panels["Plot!truth"] = {**plot_config(TRUTH_SERIES), "title": "true pose (simulator)"}
        plots = _split(plots, "Plot!truth", "column", 75)
    left = _split(camera, "Table!events", "column", 75)
    return {
        "configById": panels,
        "globalVariables": {},
        "userNodes": {},
        "playbackConfig": {"speed": 1},
        "layout": _split(left, plots, "row", 55),
    }


def layout_topics(layout: dict[str, Any]) -> set[str]:
    """Every topic a layout reads (image, annotation, plotted and table topics)."""
    topics: set[str] = set()
    for config in layout.get("configById", {}).values():
        mode = config.get("imageMode") or {}
        if mode.get("imageTopic"):
            topics.add(mode["imageTopic"])
        if mode.get("calibrationTopic"):
            topics.add(mode["calibrationTopic"])
        topics.update(mode.get("annotations") or {})
        for path in config.get("paths") or []:
            topics.add(str(path.get("value", "")).split(".", 1)[0])
        if config.get("topicPath"):
            topics.add(config["topicPath"])
    return topics


def check_layout(folder: Path, entries: dict[str, dict[str, Any]]) -> Iterator[str]:
    """The layout parses and shows the camera topic of every recording."""
    path = folder / LAYOUT_FILE
    if not path.is_file():
        yield "missing (run rovlock dataset index)"
        return
    try:
        topics = layout_topics(json.loads(path.read_text(encoding="utf-8")))
    except (OSError, ValueError, AttributeError) as exc:
        yield f"cannot be read: {exc}"
        return
    cameras = {str(e.get("camera_topic")) for e in entries.values() if e.get("camera_topic")}
    for topic in sorted(cameras - topics):
        yield f"shows no {topic}, the camera of some recordings (stale: rovlock dataset index)"
