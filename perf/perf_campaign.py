"""The campaign's grid on a folder of real recordings: how long ``rovlock plan DIR`` and the
campaign screen take to read where a campaign stands.

A bench folder (every tracker but truth x s,l x no,bubble,with, 3 s runs: 42 recordings)
gets a plan; then ``campaign_state`` is timed cold (every recording's ``/lock/event``
read, as ``rovlock plan`` does) and warm (the UI's cache: how each finished run ended
never changes, so a refresh after a run reads only the new file), beside the baseline
of listing the folder.  Prints the figures and the ratios.

Usage: python perf/perf_campaign.py [--keep DIR]
"""

from __future__ import annotations

import json
import sys
import tempfile
import time
from pathlib import Path
from typing import Any


def _median_time(fn: Any, n: int = 5) -> float:
    times = []
    for _ in range(n):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return sorted(times)[len(times) // 2]


def run(folder: Path | None = None) -> dict[str, Any]:
    from lockctl.cli.main import main as rovlock
    from recorder.campaign import campaign_state
    from recorder.plan import load_plan

    tmp = None
    if folder is None:
        tmp = tempfile.TemporaryDirectory(prefix="perf-campaign-")
        folder = Path(tmp.name) / "pool"
    trackers = "boosting,mil,medianflow,mosse,tld,kcf,csrt"
    if not (folder / "rovlock-plan.json").exists():
        bench = ["bench", "--trackers", trackers, "--duration", "3", "--jobs", "2"]
        assert rovlock([*bench, "--out", str(folder), "--json"]) in (0, 1)
        init = ["plan", "init", str(folder), "--trackers", trackers, "--repeats", "5"]
        assert rovlock([*init, "--duration", "60"]) == 0
    plan = load_plan(folder)
    assert plan is not None
    files = sorted(folder.glob("*.mcap"))
    listing = _median_time(lambda: sorted(p.name for p in folder.iterdir()))
    cold = _median_time(lambda: campaign_state(folder, plan))
    cache: dict[str, str] = {}
    campaign_state(folder, plan, ended=cache)
    warm = _median_time(lambda: campaign_state(folder, plan, ended=cache))
    state = campaign_state(folder, plan)
    out = {
        "recordings": len(files),
        "cells": len(state.cells),
        "runs_done": state.to_json()["runs_done"],
        "listing_ms": round(listing * 1e3, 2),
        "grid_cold_ms": round(cold * 1e3, 1),
        "grid_cold_ms_per_recording": round(cold * 1e3 / max(1, len(files)), 2),
        "grid_warm_ms": round(warm * 1e3, 2),
        "cold_over_listing": round(cold / listing, 1) if listing else None,
        "warm_over_listing": round(warm / listing, 1) if listing else None,
    }
    if tmp is not None:
        tmp.cleanup()
    return out


if __name__ == "__main__":
    keep = Path(sys.argv[2]) if len(sys.argv) > 2 and sys.argv[1] == "--keep" else None
    print(json.dumps(run(keep), indent=2))
