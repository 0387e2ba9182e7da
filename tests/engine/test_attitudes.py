"""The engine's attitude window picks exactly what ``pick_attitude`` picks from the same
messages: in order (its fast path), with ties, with stamps that go backwards (a vehicle
reboot) while they are in the window and after they have left it."""

from __future__ import annotations

import random

import pytest

from lockctl.core.lock_core import pick_attitude
from lockctl.engine.plumbing import Attitudes
from lockctl.video.frames import VideoFrame
from recorder.records import ImuRecord


def _frame(stamp_ns: int) -> VideoFrame:
    return VideoFrame(0, stamp_ns, "h264", b"", None, 640, 480, True, 0)


def _att(stamp_ns: int, n: int) -> ImuRecord:
    return ImuRecord(stamp_ns, 0.0, 0.0, n / 1000, 0.0, 0.0, 0.0)  # yaw tells them apart


@pytest.mark.parametrize("backwards", [0.0, 0.05])
@pytest.mark.parametrize("keep", [2, 5, 200])
@pytest.mark.parametrize("seed", range(3))
def test_the_window_picks_what_pick_attitude_picks(keep: int, seed: int, backwards: float) -> None:
    rng = random.Random(seed)
    window, kept = Attitudes(keep), []
    stamp = 10_000
    for n in range(3 * keep + 40):
        roll = rng.random()
        if roll < backwards:
            stamp -= rng.randrange(1, 50_000)  # backwards: a reboot of the vehicle's clock
        elif roll > 0.15:
            stamp += rng.randrange(1, 30_000)  # else a tie with the last one
        window.add(_att(stamp, n))
        kept = [*kept, _att(stamp, n)][-keep:]
        for probe in (stamp - 40_000, stamp - 1, stamp, stamp + 1, 0, 10**12):
            got, want = window.for_frame(_frame(probe)), pick_attitude(kept, probe)
            assert got == want, (n, probe, got, want)


def test_an_empty_window_has_none_and_a_tiny_one_is_refused() -> None:
    assert Attitudes().for_frame(_frame(5)) is None
    with pytest.raises(ValueError, match="at least 2"):
        Attitudes(1)


def test_the_fast_pick_comes_back_once_a_reboot_has_left_the_window() -> None:
    window = Attitudes(4)
    for n, stamp in enumerate([100, 200, 300, 5, 15, 25]):  # the clock restarted at 5
        window.add(_att(stamp, n))
    assert window._descents == 1  # 300 -> 5 is in the window: every pick scans it all
    window.add(_att(35, 6))
    assert window._descents == 0  # 300 has left: the newest-first pick is exact again
    assert window.for_frame(_frame(30)) == _att(25, 5)
