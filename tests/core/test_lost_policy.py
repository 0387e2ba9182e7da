"""The lost-track policies of LockCore (lockctl.core.lost_policy), over the commands sent:
``coast`` pauses a failed lock with neutral and resumes it after RESUME_FRAMES good frames,
never steering on a box that failed a check; ``trust`` stops only on the tracker's flag
and a box leaving the frame; ``stop`` is today's.  The oracle tracker ("truth") steps the
box the test gives it, so a loss and a recovery are constructed exactly."""

from __future__ import annotations

import json

import numpy as np
import pytest

from lockctl.core.control import DEFAULT_GAINS, NEUTRAL
from lockctl.core.lock_core import CoreFrame, LockCore
from lockctl.core.lock_state import LockState
from lockctl.core.lost_policy import COAST_TIMEOUT_S, RESUME_FRAMES, check_policy
from lockctl.errors import LockctlError
from lockctl.geometry import Box
from recorder.records import TrackRecord

IMG = np.zeros((480, 640, 3), np.uint8)
REF = Box(270.0, 190.0, 100.0, 100.0)
OFF = Box(300.0, 200.0, 100.0, 100.0)  # 30 px right, 10 px down: the PI loops push
GONE = Box(-200.0, -200.0, 100.0, 100.0)  # out of the frame: "outside"
SMALL = Box(300.0, 220.0, 45.0, 45.0)  # "shrink"
PERIOD = 33_333_333


def _core(policy: str, boxes: list[Box]) -> tuple[LockCore, list]:
    feed = iter(boxes)
    now = {"box": REF}

    def truth() -> Box:
        return now["box"]

    core = LockCore(tracker="truth", gains=DEFAULT_GAINS, truth=truth, policy=policy)
    core.lock(CoreFrame(0, 0, IMG), REF, None, 0)
    outs = []
    for k, box in enumerate(feed, 1):
        now["box"] = box
        outs.append(core.step(CoreFrame(k, k * PERIOD, IMG), None, k * PERIOD))
    return core, outs


def _track(out) -> TrackRecord:
    return next(r for r in out.records if isinstance(r, TrackRecord))


def test_coast_resumes_after_a_loss_and_recovery_and_never_steers_on_a_failed_box() -> None:
    boxes = [OFF] * 5 + [GONE] * 10 + [OFF] * 20
    core, outs = _core("coast", boxes)
    assert core.state == LockState.LOCKED  # it resumed by itself
    sent = [tuple(o.command) for o in outs]
    failed = [bool(_track(o).failure) for o in outs]
    assert any(failed) and not any(o.failure for o in outs)  # coasting is not a loss
    # never a thrust from a frame that failed, nor from the frames counted to the resume
    for k, (cmd, bad) in enumerate(zip(sent, failed, strict=True)):
        if bad:
            assert cmd == tuple(NEUTRAL), k
    first_bad = failed.index(True)
    last_bad = len(failed) - 1 - failed[::-1].index(True)
    # neutral from the first failed frame until the RESUME_FRAMES-th good one, which steers
    assert all(c == tuple(NEUTRAL) for c in sent[first_bad : last_bad + RESUME_FRAMES])
    assert sent[last_bad + RESUME_FRAMES] != tuple(NEUTRAL)
    assert all(c != tuple(NEUTRAL) for c in sent[last_bad + RESUME_FRAMES :])
    assert any(c != tuple(NEUTRAL) for c in sent[:first_bad])  # it steered before the loss
    kinds = [e.kind for o in outs for e in o.events]
    assert kinds == ["track_coast", "track_resume"]


def test_coast_stops_after_its_timeout() -> None:
    n = round(COAST_TIMEOUT_S * 30) + 5
    core, outs = _core("coast", [OFF] * 3 + [GONE] * n)
    assert core.state == LockState.LOST
    lost = [o for o in outs if o.failure]
    assert len(lost) == 1 and lost[0].failure == "coast_timeout"
    after = outs[outs.index(lost[0]) :]
    assert all(tuple(o.command) == tuple(NEUTRAL) for o in after)
    assert all(tuple(o.command) == tuple(NEUTRAL) for o in outs[3:])


@pytest.mark.parametrize(("policy", "lost"), [("stop", True), ("trust", False), ("coast", False)])
def test_a_shrinking_box_stops_only_under_stop(policy: str, lost: bool) -> None:
    core, outs = _core(policy, [OFF] * 3 + [SMALL] * 3)
    assert (core.state == LockState.LOST) is lost
    if policy == "trust":  # the paper's system steers on it
        assert tuple(outs[-1].command) != tuple(NEUTRAL)
    else:
        assert tuple(outs[-1].command) == tuple(NEUTRAL)


@pytest.mark.parametrize(("policy", "locked"), [("stop", True), ("trust", False), ("coast", True)])
def test_the_trackers_flag_on_its_first_update_is_a_neutral_frame_under_stop(
    policy: str, locked: bool
) -> None:
    """MOSSE's first-update flag (issue 24: its false stops of the no-disturbance series):
    under ``stop`` the first update's flag is one neutral frame and the lock goes on;
    a flag on a later update stops it; ``trust`` stops on it, as the paper's system."""
    core, outs = _core(policy, [None, *[OFF] * 8])  # the oracle flags when it has no box
    assert (core.state == LockState.LOCKED) is locked
    first = outs[0]
    assert tuple(first.command) == tuple(NEUTRAL) and _track(first).failure == "tracker"
    if policy == "stop":
        assert not first.failure and [e.kind for e in first.events] == ["track_first_flag"]
        assert first.box == REF  # the lock's box held, not steered on
        assert all(tuple(o.command) != tuple(NEUTRAL) for o in outs[1:])  # then it steers
        # the same flag on the second update ends the lock, neutral on that very frame
        core, outs = _core(policy, [OFF, None, OFF])
        assert core.state == LockState.LOST and outs[1].failure == "tracker"
        assert tuple(outs[1].command) == tuple(NEUTRAL) == tuple(outs[2].command)
    elif policy == "trust":
        assert first.failure == "tracker"


def test_trust_still_stops_on_a_box_leaving_the_frame() -> None:
    core, outs = _core("trust", [OFF] * 3 + [GONE])
    assert core.state == LockState.LOST and outs[-1].failure == "outside"
    assert tuple(outs[-1].command) == tuple(NEUTRAL)


@pytest.mark.parametrize("policy", ["stop", "coast", "trust"])
def test_every_policy_sends_neutral_on_unlock_estop_and_failsafe(policy: str) -> None:
    for end in ("unlock", "estop", "fail"):
        core, outs = _core(policy, [OFF] * 3)
        assert tuple(outs[-1].command) != tuple(NEUTRAL)
        if end == "unlock":
            out = core.unlock(10 * PERIOD)
        elif end == "estop":
            out = core.estop(10 * PERIOD)
        else:
            out = core.fail(10 * PERIOD, "link_lost")
        assert tuple(out.command) == tuple(NEUTRAL) and core.state != LockState.LOCKED


def test_the_policy_is_recorded_and_checked() -> None:
    core = LockCore(tracker="truth", gains=DEFAULT_GAINS, truth=lambda: REF, policy="trust")
    out = core.lock(CoreFrame(0, 0, IMG), REF, None, 0)
    assert json.loads(out.events[0].detail)["policy"] == "trust"
    with pytest.raises(LockctlError, match="unknown lost-track policy 'drift'"):
        check_policy("drift")


def test_lock_refuses_an_unknown_policy_in_one_line(
    tmp_path, capsys: pytest.CaptureFixture[str]
) -> None:
    from lockctl.cli.main import main

    assert main(["lock", "--policy", "drift", "--out", str(tmp_path / "rec")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "unknown lost-track policy 'drift'" in err[0]
    assert not (tmp_path / "rec").exists()
