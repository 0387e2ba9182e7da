"""The bench's scheduler: longest runs first, so two workers finish together."""

from __future__ import annotations

import argparse

from replay.bench.plan import expected_wall_s, plan, schedule


def _args(tmp_path, trackers: str = "all") -> argparse.Namespace:
    return argparse.Namespace(
        trackers=trackers,
        objects="s,l",
        disturbances="no,bubble,with",
        seeds="0",
        duration=60.0,
        jobs=2,
        gains=None,
        costs="reference",
        out=str(tmp_path / "b"),
        mode="MANUAL",
    )


def test_slow_trackers_first_and_every_run_once(tmp_path) -> None:
    specs, _ = plan(_args(tmp_path))
    order = schedule(specs)
    assert sorted(order) == list(range(len(specs)))
    names = [specs[i].tracker for i in order]
    slow = {"mil", "csrt", "boosting"}
    first = names[: 6 * len(slow)]
    assert set(first) == slow, first
    assert names[:6] == ["mil"] * 6  # the longest measured per run
    walls = [expected_wall_s(specs[i]) for i in order]
    assert walls == sorted(walls, reverse=True)
    assert names[-6:] == ["truth"] * 6


def test_two_workers_balance(tmp_path) -> None:
    """Greedy list scheduling of the estimate: the two workers end within one short run."""
    specs, _ = plan(_args(tmp_path))
    ends = [0.0, 0.0]
    for i in schedule(specs):
        w = ends.index(min(ends))
        ends[w] += expected_wall_s(specs[i])
    shortest = min(expected_wall_s(s) for s in specs)
    assert abs(ends[0] - ends[1]) <= shortest
