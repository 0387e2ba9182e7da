"""session.schema.json: an example validates, bad ones fail with a one-line reason."""

from __future__ import annotations

import copy
import re
from typing import Any

import pytest

from recorder.errors import RecorderError
from recorder.typestore import (
    SCHEMA_VERSION,
    metadata_from_mcap,
    metadata_to_mcap,
    schema_text,
    validate_metadata,
)


def example() -> dict[str, Any]:
    return {
        "schema_version": SCHEMA_VERSION,
        "acquisition": {
            "name": "with-disturb-s-csrt-r2.mcap",
            "disturbance": "with",
            "object": "s",
            "tracker": "csrt",
            "repeat": 2,
        },
        "object": {"code": "s", "description": "MakerBeam structure"},
        "disturbance": {"kind": "with", "protocol": "yaw+ yaw- surge+ surge- sway+ sway-"},
        "tracker": {
            "name": "csrt",
            "factory": "cv2.legacy.TrackerCSRT_create",
            "params": {"padding": 3.0},
            "seeds": {"srand": 0, "cv2_rng": 0},
        },
        "gains": {
            "x": {"kp": 2.0, "ki": 0.1},
            "y": {"kp": 1.5, "ki": 0.05},
            "z": {"kp": 1.5, "ki": 0.05},
            "r": {"kp": 300.0, "ki": 10.0},
        },
        "software": {"rovlock": "0.1.0", "opencv": "4.10.0", "python": "3.11.7"},
        "vehicle": {
            "url": "sim",
            "sysid": 255,
            "params": {"FS_PILOT_TIMEOUT": 3.0, "JS_GAIN": 0.5},
        },
        "video": {"source": "sim", "format": "jpeg", "width": 640, "height": 480, "fps": 30.0},
        "working_size": {"width": 640, "height": 480, "interpolation": "INTER_AREA"},
        "simulator": {"seed": 7, "object": "s", "disturbance": "with"},
        "started_ns": 1_765_000_000_000_000_000,
        "operator": {"name": "tester", "notes": "pool A"},
        "notes": "first run",
    }


def test_example_validates() -> None:
    validate_metadata(example())


def test_minimal_real_vehicle_validates() -> None:
    meta = example()
    for key in ("object", "disturbance", "vehicle", "video", "operator", "notes", "started_ns"):
        del meta[key]
    meta["simulator"] = None
    meta["working_size"] = None
    validate_metadata(meta)


def _break(path: tuple[str, ...], value: Any) -> dict[str, Any]:
    meta = copy.deepcopy(example())
    node = meta
    for key in path[:-1]:
        node = node[key]
    if value is KeyError:
        del node[path[-1]]
    else:
        node[path[-1]] = value
    return meta


@pytest.mark.parametrize(
    ("path", "value", "where"),
    [
        (("schema_version",), KeyError, "top level"),
        (("schema_version",), "one", "schema_version"),
        (("acquisition", "name"), "with-disturb-s-csrt.bag", "acquisition/name"),
        (("acquisition", "disturbance"), "wind", "acquisition/disturbance"),
        (("acquisition", "tracker"), "Go-Turn", "acquisition/tracker"),
        (("tracker", "seeds"), {"srand": "zero"}, "tracker/seeds/srand"),
        (("gains", "r"), {"kp": 1.0}, "gains/r"),
        (("gains", "x", "kp"), "fast", "gains/x/kp"),
        (("vehicle", "params", "JS_GAIN"), -1, "vehicle/params/JS_GAIN"),
        (("software",), {"rovlock": "0.1.0"}, "software"),
        (("working_size",), {"width": 0, "height": 10, "interpolation": "x"}, "working_size"),
    ],
)
def test_bad_metadata_fails_with_where(path: tuple[str, ...], value: Any, where: str) -> None:
    with pytest.raises(RecorderError) as info:
        validate_metadata(_break(path, value))
    text = str(info.value)
    assert "\n" not in text
    assert where in text


def test_mcap_metadata_form_round_trips() -> None:
    meta = example()
    record = metadata_to_mcap(meta)
    assert all(isinstance(v, str) for v in record.values())
    assert metadata_from_mcap(record) == meta


def test_schema_regex_matches_naming_grammar_file() -> None:
    import json

    pattern = json.loads(schema_text("session.schema.json"))["properties"]["acquisition"][
        "properties"
    ]["name"]["pattern"]
    regex = schema_text("acquisition-name.regex").strip()
    # the same language: named groups removed, both anchored
    assert re.sub(r"\?P<\w+>", "", regex).replace("(?:", "(") == pattern
    assert "acquisition name" in schema_text("acquisition-name.ebnf")
