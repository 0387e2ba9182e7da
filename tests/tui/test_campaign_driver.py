"""The campaign driver on a clock the test moves: the cue's countdown, marks in schedule
order with their cue-to-key times (early is negative), the planned stop asked once and
again only after RETRY_STOP_S, and the end of the lock handing the recording to the card."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

from lockctl.disturbance_schedule import PHASES
from lockctl.tui.campaign import RETRY_STOP_S, CampaignDriver
from recorder.plan import Plan, create_plan
from tests.support.fake_engine import FakeConfig, FakeEngine


class Clock:
    def __init__(self) -> None:
        self.t = 100.0

    def __call__(self) -> float:
        return self.t


def test_cues_marks_planned_stop_and_the_card(tmp_path: Path) -> None:
    create_plan(tmp_path, Plan(("kcf",), ("s",), ("with",), 1, 60.0))
    clock = Clock()
    driver = CampaignDriver.for_folder(tmp_path)
    assert driver is not None and driver.next_cell.name == "with-disturb-s-kcf"
    driver = CampaignDriver(tmp_path, driver.plan, clock=clock)
    engine = FakeEngine(FakeConfig(out_dir=tmp_path, disturbance="with", tracker="kcf"))
    snap = replace(engine.snapshot(), state="locked", recording="with-disturb-s-kcf.mcap")
    assert driver.mark_step() is None  # no run: m is a plain mark
    driver.lock_started(snap)
    clock.t += 2.2
    assert driver.poll(snap) is None
    assert "next: yaw +30 deg in 3 s" in driver.cue_text() and "[0/8]" in driver.cue_text()
    text, detail = driver.mark_step()  # early: 2.8 s before the push's start
    assert text == "yaw +30 deg done" and detail["step"] == "yaw+"
    assert detail["cue_to_key_s"] == -2.8
    clock.t += 5.0  # 7.2 s: yaw- starts at 10.5
    assert "next: yaw -30 deg in 4 s" in driver.cue_text()
    clock.t += 4.0
    assert "NOW: yaw -30 deg" in driver.cue_text()
    names = [driver.mark_step()[1]["step"] for _ in range(7)]
    assert ["yaw+", *names] == list(PHASES)
    assert driver.mark_step() is None and "all 8 steps marked" in driver.cue_text()
    clock.t = 100.0 + 60.0
    assert driver.poll(snap) == "stop"  # the plan's duration: stop, once
    clock.t += RETRY_STOP_S / 2
    assert driver.poll(snap) is None
    clock.t += RETRY_STOP_S
    assert driver.poll(snap) == "stop"  # still locked: asked again
    assert driver.finished is None
    driver.poll(replace(snap, state="idle", recording="with-disturb-s-kcf-r2.mcap"))
    assert driver.active is None and driver.finished == "with-disturb-s-kcf.mcap"
    assert driver.cue_text() == ""
