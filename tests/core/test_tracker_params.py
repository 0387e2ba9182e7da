"""Every tracker's params path either works or is a LockctlError with a one-line reason.

OpenCV's legacy wrappers take parameters through ``read()`` of a FileStorage, and each
fails in its own way: MIL's ``read()`` is not implemented (a raw cv2.error), CSRT asserts
on some values, Boosting and the 0/1 flags of KCF and CSRT silently ignore others.
"""

from __future__ import annotations

from typing import Any

import cv2
import numpy as np
import pytest

from lockctl.errors import LockctlError
from lockctl.trackers.factory import create_tracker, default_params
from lockctl.trackers.opencv import TRACKER_NAMES
from tests.support.frames import MovingTarget


@pytest.fixture(scope="module")
def scene() -> tuple[MovingTarget, list[np.ndarray]]:
    mt = MovingTarget(size=90, n=6)
    return mt, mt.frames()


def _changed(value: Any) -> Any:
    """Another value of the same type (what an operator's override would be)."""
    if isinstance(value, bool):
        return not value
    if isinstance(value, int):
        return value + 1
    if isinstance(value, float):
        return value * 0.75 if value else 0.125
    if isinstance(value, list):
        return [_changed(v) for v in value]
    return value


def _one_line(exc: BaseException, name: str) -> str:
    text = str(exc)
    assert "\n" not in text and text.startswith(f"tracker {name}:"), text
    return text


@pytest.mark.parametrize("name", TRACKER_NAMES)
def test_recorded_params_are_accepted_back_and_track(name: str, scene) -> None:
    """What a recording stores (``Tracker.params``) is what a replay hands back."""
    mt, frames = scene
    recorded = create_tracker(name).params
    assert recorded == default_params(name)
    tracker = create_tracker(name, params=recorded)
    assert tracker.params == recorded
    tracker.init(frames[0], mt.box(0))
    ok, box = tracker.update(frames[1])
    assert ok and box.w > 0


@pytest.mark.parametrize("name", TRACKER_NAMES)
def test_each_changed_param_is_applied_or_refused_in_one_line(name: str) -> None:
    applied = refused = 0
    for key, value in default_params(name).items():
        new = _changed(value)
        try:
            tracker = create_tracker(name, params={key: new})
        except LockctlError as exc:
            _one_line(exc, name)
            assert key in str(exc)
            refused += 1
            continue
        except cv2.error as exc:  # the bug: a raw OpenCV error instead of ours
            pytest.fail(f"{name} {key}={new!r}: raw cv2.error {str(exc).splitlines()[0]}")
        got = tracker.params[key]
        assert got == pytest.approx(new, rel=1e-6), f"{name} {key}: {got!r} != {new!r}"
        applied += 1
    if name == "mil":
        assert refused == len(default_params("mil")) and applied == 0
    elif default_params(name):
        assert applied > 0


def test_mil_says_it_cannot_take_parameters() -> None:
    with pytest.raises(LockctlError, match="legacy MIL cannot take parameters") as info:
        create_tracker("mil", params={"samplerSearchWinSize": 30.0})
    _one_line(info.value, "mil")


def test_opencv_assertion_and_ignored_values_are_lockctl_errors() -> None:
    with pytest.raises(LockctlError, match="number_of_scales % 2 == 1") as info:
        create_tracker("csrt", params={"number_of_scales": 34})
    _one_line(info.value, "csrt")
    with pytest.raises(LockctlError, match="did not take .*samplerSearchFactor"):
        create_tracker("boosting", params={"samplerSearchFactor": 1.5})
    with pytest.raises(LockctlError, match="did not take .*resize=2"):
        create_tracker("kcf", params={"resize": 2})
    # a 0/1 flag within range is taken, and a float32 round-off is not a refusal
    kcf = create_tracker("kcf", params={"resize": 0})
    assert kcf.params["resize"] == 0
    csrt = create_tracker("csrt", params={"scale_model_max_area": 460.8})
    assert csrt.params["scale_model_max_area"] == pytest.approx(460.8, rel=1e-6)


def test_a_changed_param_still_tracks(scene) -> None:
    mt, frames = scene
    tracker = create_tracker("kcf", params={"detect_thresh": 0.3})
    tracker.init(frames[0], mt.box(0))
    assert tracker.update(frames[1])[0]
