"""LockCore, the pure step, driven in virtual time with synthetic frames."""

from __future__ import annotations

import json

import numpy as np
import pytest

from lockctl.core.control import DEFAULT_GAINS, NEUTRAL
from lockctl.core.lock_core import CoreFrame, LockCore, pick_attitude
from lockctl.errors import LockctlError
from lockctl.geometry import Box
from lockctl.trackers.factory import create_tracker
from recorder.records import CommandRecord, EventRecord, ImuRecord, TrackRecord

W, H, S = 320, 240, 60
_TEX = np.random.default_rng(3).integers(60, 200, (S, S, 3), dtype=np.uint8)
PERIOD = 33_333_333


def frame(seq: int, dx: int = 0, dy: int = 0, covered: bool = False) -> CoreFrame:
    img = np.full((H, W, 3), 40, np.uint8)
    x, y = (W - S) // 2 + dx, (H - S) // 2 + dy
    if not covered:
        img[y : y + S, x : x + S] = _TEX
    return CoreFrame(seq, 1_000_000_000 + seq * PERIOD, img)


BOX = Box((W - S) // 2, (H - S) // 2, S, S)


def att(yaw: float, seq: int = 0) -> ImuRecord:
    return ImuRecord(1_000_000_000 + seq * PERIOD, 0.0, 0.0, yaw, 0.0, 0.0, 0.0)


def run(core: LockCore, n: int, shift: int, cover_at: int = -1) -> list:
    outs = [core.lock(frame(0), BOX, att(0.2), 0)]
    for k in range(1, n):
        f = frame(k, dx=min(k, shift), covered=k >= cover_at >= 0)
        outs.append(core.step(f, att(0.25, k), k))
    return outs


def test_lock_validates_the_box_and_stays_neutral() -> None:
    core = LockCore(tracker="kcf", gains=DEFAULT_GAINS)
    for bad in (Box(300, 200, 60, 60), Box(-5, 10, 40, 40), Box(10, 10, 0, 30)):
        with pytest.raises(LockctlError):
            core.lock(frame(0), bad, None, 0)
        assert core.state == "idle" and core.command == NEUTRAL
    out = core.step(frame(1), None, 1)
    assert out.command == NEUTRAL and out.records == ()


def test_locked_steps_steer_toward_the_target_with_the_documented_signs() -> None:
    core = LockCore(tracker="kcf", gains=DEFAULT_GAINS)
    outs = run(core, 30, shift=12)
    assert outs[0].state == "locked" and outs[0].events[0].kind == "lock_start"
    detail = json.loads(outs[0].events[0].detail)
    assert detail["roi"] == list(BOX) and detail["tracker"] == "kcf"
    last = outs[-1]
    assert last.state == "locked" and last.box is not None
    assert last.box.x == pytest.approx(BOX.x + 12, abs=1.5)
    # target to the right in the image -> dX < 0 -> sway right (y > 0); yaw 0.25 vs ref 0.2
    assert last.deviation.dx == pytest.approx(-12, abs=1.5)
    assert last.command.y > 0
    assert last.deviation.dyaw == pytest.approx(0.05, abs=1e-6)
    kinds = [type(r).__name__ for r in last.records]
    assert kinds == ["TrackRecord", "DeviationRecord", "CommandRecord"]
    cmd = last.records[-1]
    assert isinstance(cmd, CommandRecord) and (cmd.x, cmd.y, cmd.z, cmd.r) == tuple(last.command)
    assert all(r.frame_seq == 29 for r in last.records)


def test_track_lost_gives_neutral_on_that_same_frame_and_after() -> None:
    core = LockCore(tracker="kcf", gains=DEFAULT_GAINS)
    outs = run(core, 25, shift=10, cover_at=15)
    assert outs[14].state == "locked" and outs[14].command != NEUTRAL
    lost = outs[15]
    assert lost.state == "lost" and lost.command == NEUTRAL and lost.failure
    track = next(r for r in lost.records if isinstance(r, TrackRecord))
    ev = next(r for r in lost.records if isinstance(r, EventRecord))
    cmd = next(r for r in lost.records if isinstance(r, CommandRecord))
    assert not track.ok and ev.kind == "track_lost" and cmd.neutral and cmd.frame_seq == 15
    # no thrust until the operator locks again, even when the target is visible again
    assert all(o.command == NEUTRAL and o.state == "lost" for o in outs[16:])
    assert core.step(frame(30), None, 30).command == NEUTRAL


def test_the_step_is_a_pure_function_of_its_inputs() -> None:
    def strip(outs: list) -> list:
        return [
            [r._replace(update_ns=0) if isinstance(r, TrackRecord) else r for r in o.records]
            for o in outs
        ]

    a = strip(run(LockCore(tracker="csrt", gains=DEFAULT_GAINS), 20, shift=8))
    b = strip(run(LockCore(tracker="csrt", gains=DEFAULT_GAINS), 20, shift=8))
    assert a == b


def test_working_size_reports_boxes_in_camera_pixels() -> None:
    core = LockCore(tracker="kcf", gains=DEFAULT_GAINS, work_size=(160, 120))
    outs = run(core, 15, shift=10)
    assert outs[-1].state == "locked"
    assert outs[-1].box.x == pytest.approx(BOX.x + 10, abs=3)
    assert outs[-1].box.w == pytest.approx(S, abs=3)
    assert json.loads(outs[0].events[0].detail)["working_size"] == [160, 120]


def test_truth_oracle_needs_the_simulator_and_follows_the_true_box() -> None:
    with pytest.raises(LockctlError, match="simulator"):
        LockCore(tracker="truth", gains=DEFAULT_GAINS).lock(frame(0), BOX, None, 0)
    true_box = [BOX]
    core = LockCore(tracker="truth", gains=DEFAULT_GAINS, truth=lambda: true_box[0])
    core.lock(frame(0), BOX, None, 0)
    true_box[0] = Box(BOX.x - 20, BOX.y, S, S)
    out = core.step(frame(1), None, 1)
    assert out.box == true_box[0] and out.deviation.dx == pytest.approx(20)
    assert out.command.y < 0
    true_box[0] = None  # the target left the view: lost, neutral
    assert core.step(frame(2), None, 2).command == NEUTRAL and core.state == "lost"


def test_the_oracle_follows_a_fast_true_motion_that_would_be_a_jump() -> None:
    """A true box that moved 0.7 of its diagonal in one frame (a fast turn seen at a low
    frame rate) does not end the oracle's lock; it still fails when the box leaves."""
    true_box = [BOX]
    core = LockCore(tracker="truth", gains=DEFAULT_GAINS, truth=lambda: true_box[0])
    core.lock(frame(0), BOX, None, 0)
    true_box[0] = Box(BOX.x + 0.7 * 84.9, BOX.y, S, S)  # the diagonal is 84.9 px
    out = core.step(frame(1), None, 1)
    assert out.state == "locked" and out.failure == ""
    true_box[0] = Box(W - 10, BOX.y, S, S)  # mostly past the right edge
    assert core.step(frame(2), None, 2).failure == "outside" and core.state == "lost"


def test_estop_unlock_and_outside_failures_are_neutral() -> None:
    for action in ("estop", "unlock", "fail"):
        core = LockCore(tracker="kcf", gains=DEFAULT_GAINS)
        run(core, 10, shift=10)
        assert core.command != NEUTRAL
        if action == "estop":
            out = core.estop(99, 9)
        elif action == "unlock":
            out = core.unlock(99, frame_seq=9)
        else:
            out = core.fail(99, "link_lost", 9, heartbeat_age_s=2.1)
        assert out.command == NEUTRAL and out.records[-1].neutral
        assert out.state == {"estop": "stopped", "unlock": "idle", "fail": "lost"}[action]
        assert (
            out.events[0].kind
            == {"estop": "estop", "unlock": "lock_stop", "fail": "link_lost"}[action]
        )


def test_pick_attitude_takes_the_newest_at_the_frame_time() -> None:
    hist = [att(0.1, 0), att(0.2, 3), att(0.3, 6)]
    assert pick_attitude(hist, frame(4).stamp_ns).yaw == 0.2
    assert pick_attitude(hist, frame(9).stamp_ns).yaw == 0.3
    assert pick_attitude(hist[1:], frame(0).stamp_ns).yaw == 0.2
    assert pick_attitude([], 0) is None


def test_mosse_first_update_failure_is_caught_at_lock_start() -> None:
    """A box size on which MOSSE fails at its first update is adjusted, never locked on."""
    # a pinned size: MOSSE fails from its first update on this frame at 40-54, 98-108 and
    # 136-138 px (OpenCV 5.1 contrib); were it to stop failing, the test says so
    s = 100
    box = Box(W / 2 - s / 2, H / 2 - s / 2, s, s)
    t = create_tracker("mosse")
    t.init(frame(0).frame_bgr, box)
    assert not t.update(frame(0).frame_bgr)[0], "MOSSE no longer fails at 100 px here"
    core = LockCore(tracker="mosse", gains=DEFAULT_GAINS)
    out = core.lock(frame(0), box, None, 0)
    detail = json.loads(out.events[0].detail)
    assert detail["requested_roi"] == list(box) and core.ref_box != box
    assert core.ref_box.cx == pytest.approx(box.cx)
    assert core.step(frame(1), None, 1).state == "locked"
