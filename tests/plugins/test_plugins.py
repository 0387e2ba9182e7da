"""Bring-your-own tracker: the example plugin (an installed distribution with an entry point)
and module:attribute factories, listed, locked with, replayed, run on Dask and benched, and
the failures of a plugin that raises, returns a malformed box or cannot be imported."""

from __future__ import annotations

import json
import math
import subprocess
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from lockctl.cli.main import main
from lockctl.core.control import NEUTRAL
from lockctl.errors import LockctlError
from lockctl.geometry import Box
from lockctl.trackers.factory import create_tracker
from lockctl.trackers.protocol import TrackerProtocol
from recorder.read.reader import open_recording
from recorder.records import CommandRecord, EventRecord, TrackRecord
from replay.report.tables import deterministic_part
from tests.support.bench_argv import one_run
from tests.support.cli import rovlock_argv

LOCK_S = 120  # one `rovlock lock` of 1.5 s, or it is killed
REPLAY_S = 180


def _run(args: list[str], env: dict[str, str], cwd: Path, timeout: float = REPLAY_S):
    return subprocess.run(
        rovlock_argv(*args), capture_output=True, text=True, env=env, cwd=cwd, timeout=timeout
    )


def _frame(shift: int = 0) -> np.ndarray:
    rng = np.random.default_rng(3)
    img = rng.integers(0, 60, (240, 320, 3), dtype=np.uint8)
    img[80 + shift : 160 + shift, 100:200] = rng.integers(120, 255, (80, 100, 3), dtype=np.uint8)
    return img


def test_trackers_lists_the_plugins_and_a_broken_one(plugin_env, capsys) -> None:
    assert main(["trackers", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    by = {p["name"]: p for p in doc["plugins"]}
    assert by["ncc"]["loads"] is True and by["ncc"]["distribution"] == "rovlock-ncc"
    assert by["ncc"]["version"] == "0.1.0" and by["ncc"]["entry_point"] == "rovlock_ncc:NCCTracker"
    broken = by["broken"]
    assert broken["loads"] is False and broken["distribution"] == "rovlock-broken"
    assert "rovlock_missing_module" in broken["error"] and "\n" not in broken["error"]
    assert len(doc["trackers"]) == 7  # the built-ins as before
    assert main(["trackers"]) == 0
    table = capsys.readouterr().out
    assert "rovlock-ncc 0.1.0" in table and "BROKEN" in table and "Traceback" not in table


def test_the_example_follows_a_target_through_the_protocol(plugin_env) -> None:
    from rovlock_ncc import NCCTracker

    assert isinstance(NCCTracker(), TrackerProtocol)
    t = create_tracker("ncc", params={"scales": 2})
    assert (t.name, t.spec, t.source.distribution, t.source.version) == (
        "ncc",
        "ncc",
        "rovlock-ncc",
        "0.1.0",
    )
    assert t.params["scales"] == 2 and t.fixed_scale is False and t.seeds == {}
    t.init(_frame(), Box(100, 80, 100, 80))
    for shift in (2, 4, 6):
        ok, box = t.update(_frame(shift))
        assert ok and abs(box.y - (80 + shift)) <= 1 and abs(box.x - 100) <= 1
    with pytest.raises(LockctlError, match="tracker ncc: factory raised ValueError: scales"):
        create_tracker("ncc", params={"scales": 99})
    with pytest.raises(LockctlError, match="factory raised TypeError"):
        create_tracker("ncc", params={"nope": 1})


@pytest.mark.parametrize(
    ("spec", "reason", "says"),
    [
        ("faulty_trackers:Raising", "exception", "ZeroDivisionError: the plugin's own bug"),
        ("faulty_trackers:NaNBox", "malformed", "not finite"),
        ("faulty_trackers:NegativeBox", "malformed", "negative size"),
        ("faulty_trackers:WrongType", "malformed", "ok is str, not bool"),
    ],
)
def test_a_plugins_fault_is_a_failed_frame(plugin_env, spec, reason, says) -> None:
    t = create_tracker(spec)
    box = Box(100, 80, 100, 80)
    t.init(_frame(), box)
    assert t.update(_frame()) == (True, box) and t.failure == ""
    t.update(_frame())
    ok, got = t.update(_frame())  # the third update misbehaves
    assert (ok, got, t.failure) == (False, box, reason)
    assert says in t.error


def test_init_faults_and_unimportable_specs_are_one_line(plugin_env) -> None:
    t = create_tracker("faulty_trackers:InitRaises")
    with pytest.raises(LockctlError, match="^tracker initraises: init raised FileNotFoundError"):
        t.init(_frame(), Box(100, 80, 100, 80))
    for spec, says in (
        ("rovlock_nowhere:Tracker", "cannot be loaded: ModuleNotFoundError"),
        ("faulty_trackers:Nothing", "cannot be loaded: AttributeError"),
        ("broken", "'broken' (rovlock-broken 0.0.1, rovlock_missing_module"),
        ("goturn", "unknown tracker 'goturn'"),
    ):
        with pytest.raises(LockctlError, match="^" + "tracker|unknown") as info:
            create_tracker(spec)
        assert says in str(info.value) and "\n" not in str(info.value)
    seeded = create_tracker("faulty_trackers:Seeded", seed=7)
    assert seeded.impl.seeded == 7 and seeded.seeds == {"seed": 7}


def test_lock_records_a_plugin_and_contains_its_exception(plugin_env, tmp_path) -> None:
    common = ["--duration", "1.5", "--out", str(tmp_path), "--json", "--status-every", "0"]
    res = _run(
        ["lock", "--tracker", "ncc", "--tracker-param", "scales=2", *common],
        plugin_env,
        tmp_path,
        LOCK_S,
    )
    assert res.returncode == 0, res.stderr
    path = tmp_path / "no-disturb-s-ncc.mcap"
    assert json.loads(res.stdout)["file"] == str(path)
    with open_recording(path) as rec:
        trk = rec.metadata["tracker"]
        tracks = [r for r in rec.records(["/lock/track"]) if isinstance(r, TrackRecord)]
    assert (trk["name"], trk["spec"], trk["kind"]) == ("ncc", "ncc", "entry_point")
    assert (trk["distribution"], trk["version"], trk["params"]["scales"]) == (
        "rovlock-ncc",
        "0.1.0",
        2,
    )
    assert tracks and all(t.tracker == "ncc" for t in tracks)

    # a module:attribute plugin that raises on its first update: lost, neutral, recorded
    res = _run(
        ["lock", "--tracker", "faulty_trackers:RaisesAtOnce", *common], plugin_env, tmp_path, LOCK_S
    )
    assert res.returncode == 0, res.stderr
    summary = json.loads(res.stdout)
    assert summary["fail"] is True and summary["fail_reason"] == "exception"
    path = tmp_path / "no-disturb-s-raisesnow.mcap"
    with open_recording(path) as rec:
        assert rec.metadata["tracker"]["spec"] == "faulty_trackers:RaisesAtOnce"
        recs = list(rec.records(["/lock/event", "/lock/command", "/lock/track"]))
    lost = [r for r in recs if isinstance(r, EventRecord) and r.kind == "track_lost"]
    assert len(lost) == 1
    detail = json.loads(lost[0].detail)
    assert detail["reason"] == "exception" and "ZeroDivisionError" in detail["error"]
    bad = next(r for r in recs if isinstance(r, TrackRecord) and r.failure)
    assert bad.failure == "exception" and bad.frame_seq == lost[0].frame_seq
    after = [r for r in recs if isinstance(r, CommandRecord) and r.frame_seq >= bad.frame_seq]
    assert after and all((r.x, r.y, r.z, r.r) == tuple(NEUTRAL) for r in after)


@pytest.mark.timeout(600)  # two benches and five replays (about 90 s on an idle 2-core box)
def test_bench_replay_and_dask_with_plugins(plugin_env, tmp_path) -> None:
    tiny = ["--objects", "s", "--disturbances", "no", "--duration", "1.2", "--jobs", "1"]
    trackers = "ncc,mosse,faulty_trackers:NaNBox,faulty_trackers:Slow"
    a, b = tmp_path / "a", tmp_path / "b"
    assert main(["bench", "--trackers", trackers, *tiny, "--out", str(a)]) == 0
    costs = json.loads((a / "costs.json").read_text())
    # the plugins have no reference cost: measured at bench start, beside mosse's reference
    assert costs["costs_ms"]["mosse"] == 0.6 and set(costs["measured"]) == {"ncc", "nanbox", "slow"}
    assert costs["costs_ms"]["slow"] >= 55.0 and costs["costs_ms"]["ncc"] > 0
    rows = {r["tracker"]: r for r in json.loads((a / "summary.json").read_text())}
    assert rows["nanbox"]["fail"] and rows["nanbox"]["fail_reason"] == "malformed"
    assert not rows["ncc"]["fail"] and not rows["slow"]["fail"]
    # a tracker slower than a frame (33 ms) takes the newest frame when it is free: one
    # update per charged cost over the 0.7 s after the lock, not every frame
    per_run = 700.0 / (costs["costs_ms"]["slow"] + costs["overhead_ms"])
    assert per_run - 3 <= rows["slow"]["processed"] <= per_run + 2 < 18
    assert (
        main(
            [
                "bench",
                "--trackers",
                trackers,
                *tiny,
                "--out",
                str(b),
                "--costs",
                str(a / "costs.json"),
            ]
        )
        == 0
    )
    assert (a / "table.md").read_text() == (b / "table.md").read_text()
    assert (a / "summary.csv").read_text() == (b / "summary.csv").read_text()

    # replay re-creates each recorded plugin from its spec: 100 % fidelity
    recs = [str(a / f"no-disturb-s-{n}.mcap") for n in ("ncc", "nanbox", "mosse")]
    common = [*recs, "--trackers", "recorded", "--no-progress"]
    local = _run(["replay", *common, "--jobs", "1", "--out", "local"], plugin_env, tmp_path)
    assert local.returncode == 0, local.stderr
    summary = pd.read_csv(tmp_path / "local" / "summary.csv")
    own = summary[summary["tracker"] == summary["recorded_tracker"]].set_index("tracker")
    assert sorted(own.index) == ["mosse", "nanbox", "ncc"]
    assert own["fidelity"].tolist() == [100.0, 100.0, 100.0]
    assert own.loc["nanbox", "fail_reason"] == "malformed"
    dask = _run(
        ["replay", *common, "--engine", "dask", "--jobs", "1", "--out", "dask"],
        plugin_env,
        tmp_path,
    )
    assert dask.returncode == 0, dask.stderr
    got = deterministic_part(pd.read_csv(tmp_path / "dask" / "summary.csv"))
    pd.testing.assert_frame_equal(got, deterministic_part(summary))

    # --tracker-param: the named tracker with other parameters; a bad one is one line
    # in this process (the fresh-process replay of a plugin is shown above and below)
    p0_args = ["replay", recs[0], "--trackers", "ncc", "--tracker-param", "scales=0"]
    assert main([*p0_args, "--jobs", "1", "--out", str(tmp_path / "p0"), "--no-progress"]) == 0
    assert json.loads((tmp_path / "p0" / "replay.json").read_text())["tracker_params"] == {
        "scales": 0
    }
    p0 = pd.read_csv(tmp_path / "p0" / "summary.csv").iloc[0]
    assert p0["processed"] > 0 and "could not start" not in str(p0["note"])
    assert (
        main(
            [
                "replay",
                recs[0],
                "--trackers",
                "ncc",
                "--tracker-param",
                "scales",
                "--out",
                str(tmp_path / "p1"),
            ]
        )
        == 2
    )

    # where the plugin is not installed: one line naming the spec and the distribution
    bare = {k: v for k, v in plugin_env.items() if k != "PYTHONPATH"}
    res = _run(
        [
            "replay",
            recs[0],
            recs[2],
            "--trackers",
            "recorded",
            "--jobs",
            "1",
            "--out",
            "bare",
            "--no-progress",
        ],
        bare,
        tmp_path,
    )
    assert res.returncode == 1, res.stderr
    line = next(x for x in res.stderr.splitlines() if "no-disturb-s-ncc.mcap" in x)
    assert "'ncc'" in line and "rovlock-ncc 0.1.0" in line and "Traceback" not in res.stderr
    assert len(pd.read_csv(tmp_path / "bare" / "summary.csv")) == 1  # mosse still replayed
    assert not math.isnan(own.loc["ncc", "median_position_error_px"])


def test_a_broken_plugin_breaks_no_other_command(plugin_env, tmp_path, capsys) -> None:
    assert main(["bench", "--trackers", "broken", "--out", str(tmp_path / "x")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "rovlock-broken" in err and "rovlock_missing_module" in err
    assert not (tmp_path / "x").exists()
    assert main(["lock", "--tracker", "rovlock_nowhere:T", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "ModuleNotFoundError" in err
    assert main(one_run(tmp_path / "y")) == 0


def test_the_live_setup_screen_lists_the_plugins(plugin_env) -> None:
    import asyncio

    from textual.app import App

    from lockctl.trackers.registry import tracker_name
    from lockctl.tui.screens.setup import Experiment, SetupScreen

    tracker_name("faulty_trackers:Slow")  # a module:attribute given to `live --tracker`
    chosen: list[object] = []

    class Host(App[None]):
        def on_mount(self) -> None:
            self.push_screen(
                SetupScreen(Experiment("csrt", "s", "no"), simulator=True), chosen.append
            )

    async def drive() -> list[str]:
        app = Host()
        async with app.run_test(size=(80, 40)) as pilot:
            for _ in range(50):  # bounded: the screen is up within a few frames
                if isinstance(app.screen, SetupScreen):
                    break
                await pilot.pause(0.05)
            names = [b.name for b in app.screen.query_one("#tracker").query("RadioButton")]
            await pilot.click("#tracker-ncc")
            await pilot.press("ctrl+s")
            await pilot.pause(0.1)
        return [str(n) for n in names]

    names = asyncio.run(drive())
    assert names[:8] == ["boosting", "mil", "medianflow", "mosse", "tld", "kcf", "csrt", "truth"]
    assert "ncc" in names and "slow" in names and "broken" not in names  # broken: no load
    assert chosen and getattr(chosen[0], "tracker", None) == "ncc"
