"""Hostile plugin trackers in `rovlock bench` and `rovlock replay` (real commands, real
processes): each hostile run is that run's FAIL with its reason, every other tracker's
results are kept, the command ends by itself and `--json` stays JSON.  And the tracker
step itself (lockctl.core.tracking.TrackerRun) against each of them, in this process."""

from __future__ import annotations

import json
import subprocess
import sys
import time

import numpy as np
import pandas as pd
import pytest

from lockctl.core.tracking import TrackerRun
from lockctl.geometry import Box

HOSTILE = {
    "exits": ("exception", "SystemExit: 3"),
    "interrupts": ("exception", "KeyboardInterrupt"),
    "blocks": ("timeout", "did not return within the 0.5 s deadline"),
    "sleeps": ("timeout", "did not return within the 0.5 s deadline"),
    "nans": ("malformed", "not finite"),
    "vanishes": ("exception", "exited with status 7"),
}
CLASS = {
    "exits": "Exits",
    "interrupts": "Interrupts",
    "blocks": "Blocks",
    "sleeps": "Sleeps",
    "nans": "NaNs",
    "vanishes": "Vanishes",
}


def _spec(name: str) -> str:
    return f"hostile_updates:{CLASS[name]}"


def _run(args: list[str], env: dict[str, str], timeout: float = 240):
    return subprocess.run(
        [sys.executable, "-m", "lockctl", *args],
        capture_output=True,
        text=True,
        env=env,
        timeout=timeout,
    )


def test_the_tracker_step_contains_every_hostile_plugin(plugin_env) -> None:
    img = np.zeros((240, 320, 3), np.uint8)
    img[80:160, 100:200] = 200
    box = Box(100, 80, 100, 80)
    for name, (reason, says) in HOSTILE.items():
        run = TrackerRun.start(_spec(name), img, box, deadline_s=0.5)
        assert run.isolation == "process"
        steps = [run.update(img) for _ in range(3)]
        assert all(s.failure == "" and s.box == box for s in steps), (name, steps)
        t0 = time.monotonic()
        st = run.update(img)  # the fourth misbehaves
        took = time.monotonic() - t0
        assert (st.failure, st.tracker_ok, st.box) == (reason, False, box), (name, st)
        assert says in st.error, (name, st.error)
        assert took < 0.5 + 0.5, (name, took)  # the deadline and a poll slice, not 5 s
        run.close()
    # a built-in runs in process and is judged by the same deadline when it returns
    kcf = TrackerRun.start("kcf", img, box, deadline_s=1e-9)
    assert kcf.isolation == "in-process"
    st = kcf.update(img)
    assert st.failure == "timeout" and "past the 1e-09 s deadline" in st.error


@pytest.mark.timeout(600)
def test_bench_and_replay_keep_the_other_trackers_and_fail_the_hostile_runs(
    plugin_env, tmp_path
) -> None:
    hostile = ["exits", "blocks", "nans"]
    trackers = ",".join([*(_spec(n) for n in hostile), "hostile_updates:Prints", "mosse"])
    bench = tmp_path / "bench"
    res = _run(
        [
            "bench",
            "--trackers",
            trackers,
            "--objects",
            "s",
            "--disturbances",
            "no",
            "--duration",
            "2.5",
            "--jobs",
            "1",
            "--out",
            str(bench),
            "--json",
        ],
        plugin_env,
    )
    assert res.returncode == 0, res.stderr
    rows = {r["tracker"]: r for r in json.loads(res.stdout)}  # the printer's lines: stderr
    assert "HELLO FROM THE PLUGIN" in res.stderr and "Traceback" not in res.stderr
    assert set(rows) == {*hostile, "prints", "mosse"}
    for name in hostile:
        assert rows[name]["fail"] and rows[name]["fail_reason"] == HOSTILE[name][0], rows[name]
    assert not rows["mosse"]["fail"] and rows["mosse"]["processed"] > 30
    assert not rows["prints"]["fail"]
    with (bench / "summary.json").open() as f:
        assert len(json.load(f)) == 5

    # replay of the bench's MOSSE recording with the hostile trackers beside KCF, in
    # this process's worker pool (--jobs 2) and in line (--jobs 1)
    rec = str(bench / "no-disturb-s-mosse.mcap")
    names = ["exits", "interrupts", "blocks", "vanishes"]
    for jobs in ("1", "2"):
        out = tmp_path / f"replay{jobs}"
        res = _run(
            [
                "replay",
                rec,
                "--trackers",
                ",".join([*(_spec(n) for n in names), "kcf"]),
                "--pace",
                "every",
                "--jobs",
                jobs,
                "--out",
                str(out),
                "--no-progress",
                "--tracker-deadline",
                "0.5",
            ],
            plugin_env,
        )
        assert res.returncode == 0, res.stderr
        summary = pd.read_csv(out / "summary.csv").set_index("tracker")
        assert sorted(summary.index) == sorted([*names, "kcf"])
        assert not summary.loc["kcf", "fail"] and summary.loc["kcf", "processed"] > 30
        for name in names:
            reason, says = HOSTILE[name]
            assert summary.loc[name, "fail"] and summary.loc[name, "fail_reason"] == reason
            assert says in str(summary.loc[name, "note"]), summary.loc[name, "note"]
