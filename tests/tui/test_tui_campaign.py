"""The campaign in the real app, with the real Engine and the built-in simulator (real UDP
on 127.0.0.1): the campaign screen, planned runs that end by themselves, the verdict card,
keep and discard, the grid after each run; a discarded run flagged in the manifest and
left out of rovlock replay and rovlock report."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from textual.widgets import DataTable

import lockctl.engine as engine_mod
from lockctl.cli.main import main as rovlock
from lockctl.tui.app import make_app
from lockctl.tui.screens.campaign import CampaignScreen
from lockctl.tui.screens.verdict import VerdictScreen
from recorder.campaign import ended_of
from recorder.plan import load_plan
from tests.support.wait import wait_until_async

KEY = ("no", "s", "kcf")


def first_frame(app) -> bool:
    if app.main.local_alerts:
        raise AssertionError(f"engine did not start: {app.main.local_alerts}")
    return app.main.camera.frame_seq >= 0


async def one_run(pilot, app, *, estop: bool = False) -> VerdictScreen:
    """Lock on a centred box; the run ends by the plan (or by the e-stop); the card shows."""
    cards = app.card_shown
    await pilot.press("c", "enter")
    await wait_until_async(pilot, lambda: app.campaign.active is not None, timeout_s=15, what="run")
    await wait_until_async(
        pilot, lambda: "ends in" in app.main.cue_text, timeout_s=5, what="cue line"
    )
    if estop:
        await pilot.press("space")
    await wait_until_async(pilot, lambda: app.card_shown > cards, timeout_s=30, what="verdict card")
    await wait_until_async(pilot, lambda: isinstance(app.screen, VerdictScreen), what="card on top")
    return app.screen


async def test_campaign_screen_planned_runs_card_keep_discard(tmp_path: Path, capsys) -> None:
    out = tmp_path / "pool"
    assert (
        rovlock(
            ["plan", "init", str(out), "--trackers", "kcf,mosse", "--objects", "s"]
            + ["--disturbances", "no", "--repeats", "2", "--duration", "60"]
        )
        == 0
    )
    config = engine_mod.EngineConfig(vehicle="sim", out_dir=out, tracker="mosse")
    app = make_app(config, campaign_duration_s=2.0)
    assert app.campaign is not None and app.campaign.next_cell.key == KEY
    async with app.run_test(size=(80, 24)) as pilot:
        await wait_until_async(pilot, lambda: first_frame(app), timeout_s=40, what="first frame")
        await pilot.press("n")  # the campaign screen: the grid, cursor on the next cell
        await wait_until_async(
            pilot, lambda: isinstance(app.screen, CampaignScreen), what="campaign"
        )
        table = app.screen.query_one(DataTable)
        assert table.row_count == 2
        row = table.get_row_at(table.cursor_row)
        assert row[0] == "> no s kcf" and row[1] == "0/2" and row[5] == "2"
        await pilot.press("enter")  # choose it: the engine's tracker becomes kcf
        await wait_until_async(
            pilot, lambda: app.main.snapshot.tracker == "kcf", what="cell chosen"
        )
        assert app.main.snapshot.recording == "no-disturb-s-kcf.mcap"

        card = await one_run(pilot, app)  # ends by itself at the (shortened) duration
        assert card.card.ended == "planned" and card.card.lock_s >= 1.9
        assert card.card.processed > 10 and card.card.processed_fps > 5
        await pilot.press("k")
        await wait_until_async(pilot, lambda: app.campaign.state.cell(KEY).of("done"), what="kept")
        assert load_plan(out).verdict("no-disturb-s-kcf.mcap") == "keep"
        assert app.main.snapshot.command == (0, 0, 500, 0)  # neutral after the planned stop

        card = await one_run(pilot, app, estop=True)  # the e-stop: a run that does not count
        assert card.card.ended == "e-stop"
        await pilot.press("k")
        await wait_until_async(
            pilot, lambda: app.campaign.state.cell(KEY).of("failed"), what="failed"
        )

        card = await one_run(pilot, app)
        assert card.card.file == "no-disturb-s-kcf-r3.mcap"
        await pilot.press("d")
        await wait_until_async(
            pilot, lambda: app.campaign.state.cell(KEY).of("discarded"), what="disc"
        )

        await pilot.press("n")  # the grid after the runs
        await wait_until_async(
            pilot, lambda: isinstance(app.screen, CampaignScreen), what="campaign"
        )
        table = app.screen.query_one(DataTable)
        row = table.get_row_at(0)
        assert list(row[1:6]) == ["1/2", "1", "1", "0", "1"], row
        assert "r1 planned k" in row[6] and "!r2 e-stop k" in row[6] and "xr3 planned d" in row[6]
        await pilot.press("escape")
        await pilot.press("q")
        await wait_until_async(pilot, lambda: not app.is_running, timeout_s=20, what="exit")
    # the planned stop went through the engine's stop path: the lock_stop says planned
    assert ended_of(out / "no-disturb-s-kcf.mcap") == "planned"
    capsys.readouterr()
    assert rovlock(["plan", str(out), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    cell = doc["cells"][0]
    assert (cell["done"], cell["failed"], cell["discarded"], cell["missing"]) == (1, 1, 1, 1)
    assert [r["state"] for r in cell["runs"]] == ["done", "failed", "discarded"]
    assert doc["next"] == "no-disturb-s-kcf"
    _discarded_left_out(out, tmp_path, capsys)


def _discarded_left_out(out: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """The discarded run: on disk, flagged in the manifest, out of replay and report."""
    assert (out / "no-disturb-s-kcf-r3.mcap").is_file()
    assert rovlock(["dataset", "index", str(out)]) == 0
    rows = {r["file"]: r for r in json.loads((out / "manifest.json").read_text())["recordings"]}
    assert rows["no-disturb-s-kcf-r3.mcap"]["discarded"] is True
    assert rows["no-disturb-s-kcf.mcap"]["discarded"] is False
    capsys.readouterr()
    assert rovlock(["dataset", "check", str(out)]) == 0
    checked = capsys.readouterr().out
    assert "plan: 1 of 4 planned runs done" in checked
    assert "no-disturb-s-kcf: 1/2 done, 1 missing, 1 failed, 1 discarded" in checked
    res = tmp_path / "res"
    args = ["replay", str(out), "--trackers", "recorded", "--jobs", "1", "--no-progress"]
    assert rovlock([*args, "--out", str(res)]) == 0
    err = capsys.readouterr().err
    assert "no-disturb-s-kcf-r3.mcap left out: discarded" in err
    summary = json.loads((res / "summary.json").read_text())
    assert sorted(r["recording"] for r in summary) == [
        "no-disturb-s-kcf-r2.mcap",
        "no-disturb-s-kcf.mcap",
    ]
    everything = tmp_path / "all"
    assert rovlock([*args, "--include-discarded", "--out", str(everything)]) == 0
    assert len(json.loads((everything / "summary.json").read_text())) == 3
    capsys.readouterr()
    assert rovlock(["report", str(everything)]) == 0  # the report of all three leaves it out
    got = capsys.readouterr()
    assert "no-disturb-s-kcf-r3.mcap left out" in got.err
    assert "(0/2 FAIL)" in (everything / "table.md").read_text()  # two runs, not three
    assert rovlock(["report", str(everything), "--include-discarded"]) == 0
    assert "left out" not in capsys.readouterr().err
    assert "(0/3 FAIL)" in (everything / "table.md").read_text()


async def test_with_run_cues_and_marks_the_pushes_in_schedule_order(tmp_path: Path) -> None:
    """A `with` run: the cue counts down to each push of the one schedule (compressed
    here: the pushes 0.5 s apart; the oracle tracker, which does not lose the target), m
    marks each done, the recording has the eight mark events with the pushes' names in
    order and the cue-to-key times; the card lists them."""
    from lockctl.disturbance_schedule import PHASES, schedule
    from recorder.read.reader import open_recording

    out = tmp_path / "pool"
    assert rovlock(["plan", "init", str(out), "--trackers", "truth", "--objects", "s",
                    "--disturbances", "with", "--duration", "60"]) == 0  # fmt: skip
    timing = {"start_s": 3.0, "duration_s": 0.3, "pause_s": 0.2}
    config = engine_mod.EngineConfig(
        vehicle="sim", out_dir=out, tracker="truth", disturbance="with"
    )
    app = make_app(config, campaign_duration_s=30.0, campaign_timing=timing)
    steps = schedule("with", 30.0, **timing)
    assert [s.name for s in steps] == list(PHASES)
    async with app.run_test(size=(80, 24)) as pilot:
        await wait_until_async(pilot, lambda: first_frame(app), timeout_s=40, what="first frame")
        await pilot.press("c", "enter")
        await wait_until_async(
            pilot, lambda: app.campaign.active is not None, timeout_s=15, what="run"
        )
        await wait_until_async(
            pilot,
            lambda: "next: yaw +30 deg in 1 s" in app.main.cue_text,
            what=f"countdown {app.main.cue_text!r}",
        )
        for i, step in enumerate(steps):
            await wait_until_async(
                pilot,
                lambda s=step: f"NOW: {s.describe()}" in app.main.cue_text,
                what=step.name,
            )
            assert f"[{i}/8]" in app.main.cue_text
            await pilot.press("m")
        await wait_until_async(pilot, lambda: "all 8 steps marked" in app.main.cue_text, what="all")
        await pilot.press("s")  # the operator stops before the planned end
        await wait_until_async(pilot, lambda: isinstance(app.screen, VerdictScreen), timeout_s=30)
        card = app.screen.card
        # the operator's stop (under heavy load a failsafe may have come first: still not
        # the planned end, and the marks are recorded either way)
        assert card.ended != "planned" and [m.step for m in card.marked] == list(PHASES)
        await pilot.press("k")
        await pilot.press("q")
        await wait_until_async(pilot, lambda: not app.is_running, timeout_s=20, what="exit")
    with open_recording(out / "with-disturb-s-truth.mcap") as rec:
        events = list(rec.records(["/lock/event"]))
        marks = [json.loads(r.detail) for r in events if r.kind == "mark"]
        start = next(r.stamp_ns for r in events if r.kind == "lock_start")
        pushed = next(r.stamp_ns for r in rec.records(["/sim/truth"]) if r.phase == "yaw+")
    # the simulator's schedule restarted with the lock: its first push (the protocol's
    # 5 s in, uncompressed there) comes 5 s after the lock, as the cues would say (plus
    # the way of the restart request from the UI: up to about a second under load)
    assert 4.9 < (pushed - start) / 1e9 < 7.0, (pushed - start) / 1e9
    assert [m["step"] for m in marks] == list(PHASES)
    assert [m["text"] for m in marks][:2] == ["yaw +30 deg done", "yaw -30 deg done"]
    for m, step in zip(marks, steps, strict=True):
        # pressed once the cue said NOW: after the step's start
        assert 0 <= m["cue_to_key_s"] < 10.0, m
        assert m["series"] == "with" and m["step_index"] == steps.index(step)
    assert load_plan(out).verdict("with-disturb-s-truth.mcap") == "keep"
