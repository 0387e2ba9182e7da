"""The seven trackers on generated frames: accuracy, determinism, failure handling, bad input."""

from __future__ import annotations

import math

import numpy as np
import pytest

from lockctl.errors import LockctlError
from lockctl.geometry import Box
from lockctl.trackers.factory import create_tracker, default_params
from lockctl.trackers.opencv import ALL_TRACKERS, TRACKER_NAMES, tracker_info
from tests.support.frames import MovingTarget

# What each tracker reaches on MovingTarget(size=90, n=90) (a 90 px textured square on a
# Lissajous path of +-60 px, <= 4 px a frame, camera noise sigma 6), measured with
# OpenCV 5.1 contrib, asserted with a margin:  max centre error px, min IoU with truth.
# measured:   boosting 1.0/0.98  mil 3.2/0.92  medianflow 0.9/0.97  mosse 1.4/0.96
#             tld 0.9/0.97  kcf 7.2/0.81  csrt 2.9/0.83 (CSRT's scale breathes a little)
ACCURACY: dict[str, tuple[float, float]] = {
    "boosting": (3.0, 0.90),
    "mil": (6.0, 0.85),
    "medianflow": (3.0, 0.90),
    "mosse": (3.0, 0.90),
    "tld": (3.0, 0.90),
    "kcf": (10.0, 0.70),
    "csrt": (6.0, 0.75),
}


@pytest.fixture(scope="module")
def scene() -> tuple[MovingTarget, list[np.ndarray]]:
    mt = MovingTarget(size=90, n=90)
    return mt, mt.frames()


def _run(name: str, mt: MovingTarget, frames: list[np.ndarray], n: int, seed: int = 0):
    tracker = create_tracker(name, seed=seed)
    tracker.init(frames[0], mt.box(0))
    return [tracker.update(f) for f in frames[1:n]]


def test_names_are_the_papers_seven_plus_truth() -> None:
    assert TRACKER_NAMES == ("boosting", "mil", "medianflow", "mosse", "tld", "kcf", "csrt")
    assert ALL_TRACKERS == TRACKER_NAMES + ("truth",)
    infos = tracker_info()
    assert [i.name for i in infos] == list(TRACKER_NAMES)
    assert all(i.available and i.factory.startswith("cv2.legacy.Tracker") for i in infos)


@pytest.mark.parametrize("name", TRACKER_NAMES)
def test_follows_a_moving_textured_target(name: str, scene) -> None:
    mt, frames = scene
    max_err, min_iou = ACCURACY[name]
    out = _run(name, mt, frames, mt.n)
    errs, ious = [], []
    for i, (ok, box) in enumerate(out, start=1):
        assert ok, f"{name} lost the target at frame {i}"
        assert isinstance(box.x, float) and isinstance(box.w, float)
        truth = mt.box(i)
        errs.append(math.hypot(box.cx - truth.cx, box.cy - truth.cy))
        ious.append(box.iou(truth))
    # the target really moves: a box left where it started would be far off
    travel = max(
        math.hypot(mt.box(i).cx - mt.box(0).cx, mt.box(i).cy - mt.box(0).cy) for i in range(mt.n)
    )
    assert travel > 50
    assert max(errs) <= max_err, f"{name}: max centre error {max(errs):.2f} px"
    assert min(ious) >= min_iou, f"{name}: min IoU {min(ious):.3f}"


@pytest.mark.parametrize("name", TRACKER_NAMES)
def test_two_runs_give_identical_boxes(name: str, scene) -> None:
    mt, frames = scene
    first = _run(name, mt, frames, 30, seed=3)
    second = _run(name, mt, frames, 30, seed=3)
    assert first == second


@pytest.mark.parametrize("name", ["mil", "tld"])
def test_rand_users_are_deterministic_whatever_ran_before(name: str, scene) -> None:
    # MIL and TLD draw from C rand(): a second instance, other libc rand() users in
    # between, or two instances interleaved must not change the boxes
    import ctypes
    import ctypes.util

    libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6")
    mt, frames = scene
    alone = _run(name, mt, frames, 20, seed=5)
    for _ in range(1000):
        libc.rand()
    a, b = create_tracker(name, seed=5), create_tracker(name, seed=5)
    a.init(frames[0], mt.box(0))
    libc.rand()
    b.init(frames[0], mt.box(0))
    got_a, got_b = [], []
    for f in frames[1:20]:
        got_a.append(a.update(f))
        libc.rand()
        got_b.append(b.update(f))
    assert got_a == alone and got_b == alone
    assert a.seeds == {"srand": 5, "cv2_rng": 5}


def test_ok_false_keeps_the_last_good_box(scene) -> None:
    mt, frames = scene
    tracker = create_tracker("mosse")
    tracker.init(frames[0], mt.box(0))
    ok, good = tracker.update(frames[1])
    assert ok
    blank = np.full_like(frames[0], 80)  # the target is gone: MOSSE's PSR collapses
    results = [tracker.update(blank) for _ in range(5)]
    assert any(not ok for ok, _ in results)
    for ok, box in results:
        if not ok:
            assert box == tracker.last_box and box.w > 0 and box.h > 0


def test_params_override_is_applied_and_reported() -> None:
    assert default_params("kcf")["detect_thresh"] == pytest.approx(0.5)
    t = create_tracker("kcf", params={"detect_thresh": 0.3})
    assert t.params["detect_thresh"] == pytest.approx(0.3)
    mf = create_tracker("medianflow", params={"pointsInGrid": 7, "winSize": [5, 5]})
    assert mf.params["pointsInGrid"] == 7 and mf.params["winSize"] == [5, 5]


def test_grayscale_frames_are_converted(scene) -> None:
    mt, frames = scene
    t = create_tracker("boosting")  # legacy Boosting itself refuses gray frames
    t.init(frames[0][:, :, 1].copy(), mt.box(0))
    ok, box = t.update(frames[1][:, :, 1].copy())
    assert ok and box.iou(mt.box(1)) > 0.8


def test_truth_tracker_returns_the_oracle_box(scene) -> None:
    mt, frames = scene
    answers = [Box(10.0, 20.0, 30.0, 40.0), None, Box(11.5, 20.0, 30.0, 40.0)]
    t = create_tracker("truth", truth=lambda: answers.pop(0))
    t.init(frames[0], Box(5, 5, 30, 30))
    assert t.update(frames[1]) == (True, Box(10.0, 20.0, 30.0, 40.0))
    assert t.update(frames[2]) == (False, Box(10.0, 20.0, 30.0, 40.0))
    assert t.update(frames[3]) == (True, Box(11.5, 20.0, 30.0, 40.0))
    assert t.params == {} and t.seeds == {}


@pytest.mark.parametrize(
    ("box", "words"),
    [
        (Box(100, 100, 0, 50), "positive width"),
        (Box(100, 100, -20, 50), "positive width"),
        (Box(100, 100, 50, float("nan")), "finite"),
        (Box(600, 100, 90, 90), "not wholly inside"),
        (Box(-5, 100, 90, 90), "not wholly inside"),
        (Box(100, 100, 1.5, 1.5), "smaller than"),
    ],
)
@pytest.mark.parametrize("name", ["mil", "tld", "boosting", "csrt"])
def test_bad_init_box_is_refused_before_opencv(name: str, box: Box, words: str, scene) -> None:
    _, frames = scene
    with pytest.raises(LockctlError, match=words):
        create_tracker(name).init(frames[0], box)


def test_other_bad_input(scene) -> None:
    mt, frames = scene
    with pytest.raises(LockctlError, match="unknown tracker 'goturn'"):
        create_tracker("goturn")
    with pytest.raises(LockctlError, match="unknown parameter"):
        create_tracker("csrt", params={"nope": 1})
    with pytest.raises(LockctlError, match="must be like"):
        create_tracker("kcf", params={"detect_thresh": "high"})
    with pytest.raises(LockctlError, match="seed"):
        create_tracker("mil", seed=-1)
    with pytest.raises(LockctlError, match="truth function"):
        create_tracker("truth")
    t = create_tracker("kcf")
    with pytest.raises(LockctlError, match="before init"):
        t.update(frames[0])
    with pytest.raises(LockctlError, match="uint8"):
        t.init(frames[0].astype(np.float32), mt.box(0))
    t.init(frames[0], mt.box(0))
    with pytest.raises(LockctlError, match="at init"):
        t.update(frames[1][:240, :320].copy())


@pytest.mark.parametrize("name", TRACKER_NAMES)
def test_a_fractional_box_is_tracked(name: str, scene) -> None:
    # a box as the simulator's truth gives it (legacy Boosting segfaulted on such a box)
    mt, frames = scene
    b = mt.box(0)
    box = Box(b.x + 0.08, b.y + 0.25, b.w - 0.4, b.h - 0.3)  # fractions .6 and .7
    t = create_tracker(name)
    t.init(frames[0], box)
    for i in range(1, 4):
        ok, got = t.update(frames[i])
        assert ok and got.iou(mt.box(i)) > 0.6
