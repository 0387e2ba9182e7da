"""``rovlock bench`` argv of one short run (one tracker, object s, no disturbance), shared
by tests/bench and tests/plugins."""

from __future__ import annotations

from pathlib import Path


def one_run(
    out: Path, *, tracker: str = "mosse", duration: float = 1.0, extra: tuple[str, ...] = ()
) -> list[str]:
    return [
        "bench",
        "--trackers",
        tracker,
        "--objects",
        "s",
        "--disturbances",
        "no",
        "--duration",
        f"{duration:g}",
        *extra,
        "--out",
        str(out),
    ]
