"""The newest-frame rule (lockctl.core.newest_frame) on small explicit inputs."""

from __future__ import annotations

from lockctl.core.newest_frame import NewestFrame, Taken, schedule

STAMPS = [0, 10, 20, 30, 40, 50]  # a 100 fps camera, ns for short


def test_a_fast_tracker_takes_every_frame_when_it_arrives() -> None:
    assert schedule(STAMPS, [4] * 6, free_at_ns=0) == [Taken(i, s) for i, s in enumerate(STAMPS)]


def test_a_slow_tracker_takes_the_newest_frame_and_skips_the_others() -> None:
    # 25 per update: busy until 25 (frames 10 and 20 arrived: 20 is taken at 25, 10
    # skipped), then until 50 (30 and 40 skipped: 50 is there at 50 and taken)
    got = schedule(STAMPS, [25] * 6, free_at_ns=0)
    assert got == [Taken(0, 0), Taken(2, 25), Taken(5, 50)]


def test_a_frame_stamped_when_the_tracker_is_free_has_arrived() -> None:
    # busy until exactly 20: frame 20 is there, so frame 10 is skipped for it
    assert schedule([0, 10, 20], [20, 5, 5], free_at_ns=0) == [Taken(0, 0), Taken(2, 20)]
    rule = NewestFrame(20)
    assert not rule.takes(20) and rule.takes(21) and rule.takes(None)


def test_the_start_waits_for_the_frame_or_for_the_tracker() -> None:
    rule = NewestFrame(15)
    assert rule.start(10) == 15  # the frame waited for the tracker
    assert rule.start(30) == 30  # the tracker waited for the frame
    assert rule.took(10, 7) == 15 and rule.busy_until == 22


def test_costs_are_taken_in_order_of_the_frames_taken() -> None:
    # the first update is slow (35), the next ones fast: 10, 20, 30 arrive meanwhile
    got = schedule(STAMPS, [35, 1, 1, 1], free_at_ns=0)
    assert got == [Taken(0, 0), Taken(3, 35), Taken(4, 40), Taken(5, 50)]


def test_the_last_frame_is_taken_when_nothing_follows() -> None:
    assert schedule([0, 10], [100, 1], free_at_ns=0) == [Taken(0, 0), Taken(1, 100)]
    assert schedule([], [], free_at_ns=0) == []
