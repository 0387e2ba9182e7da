"""`rovlock trackers [--json]`: all seven listed and available; exit 1 when one is missing."""

from __future__ import annotations

import json

import cv2
import pytest

from lockctl.cli.main import main
from lockctl.trackers.opencv import TRACKER_NAMES


def test_json_lists_all_seven_available(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["trackers", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["opencv"] == cv2.__version__
    assert [t["name"] for t in doc["trackers"]] == list(TRACKER_NAMES)
    for t in doc["trackers"]:
        assert t["available"] is True
        assert t["factory"].startswith("cv2.legacy.Tracker")
        assert hasattr(cv2.legacy, t["factory"].removeprefix("cv2.legacy."))
        assert isinstance(t["params"], dict)
    by_name = {t["name"]: t for t in doc["trackers"]}
    assert by_name["csrt"]["params"]["use_hog"] == 1
    assert by_name["mosse"]["params"] == {}


def test_table(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["trackers"]) == 0
    out = capsys.readouterr().out
    for name in TRACKER_NAMES:
        assert f"{name} " in out
    assert "MISSING" not in out


def test_a_missing_tracker_fails(monkeypatch, capsys: pytest.CaptureFixture[str]) -> None:
    monkeypatch.delattr(cv2.legacy, "TrackerTLD_create")
    assert main(["trackers", "--json"]) == 1
    captured = capsys.readouterr()
    tld = next(t for t in json.loads(captured.out)["trackers"] if t["name"] == "tld")
    assert tld["available"] is False and "opencv-contrib" in tld["reason"]
    assert "missing: tld" in captured.err
