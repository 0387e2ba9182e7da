"""The app's side of the campaign (lockctl/tui/campaign.py drives it): the campaign
screen, choosing a cell, the cue line, the planned stop, the push marks and the verdict
card.  A mixin of :class:`lockctl.tui.app.RovlockApp`, kept apart so the app stays the
engine's plumbing."""

from __future__ import annotations

import time
from functools import partial
from pathlib import Path
from typing import TYPE_CHECKING

from textual import work

from lockctl.core.lock_state import LockState
from lockctl.engine.config import EngineSnapshot
from lockctl.tui.campaign import CampaignDriver
from lockctl.tui.screens.campaign import CampaignScreen, Key
from lockctl.tui.screens.verdict import VerdictScreen
from recorder.errors import RecorderError
from recorder.run_card import RunCard, run_card

if TYPE_CHECKING:
    from lockctl.tui.app import RovlockApp

#: how long the card waits for the recording to be finished (renamed from .part)
FINISH_WAIT_S = 30.0


class CampaignMixin:
    campaign: CampaignDriver | None
    card_shown: int  # cards shown so far (tests wait on it)

    @property
    def _app(self) -> RovlockApp:
        return self  # type: ignore[return-value]

    def current_cell(self) -> Key | None:
        snap = self._app.main.snapshot
        cfg = self._app.config
        if snap is not None:
            return (snap.disturbance, snap.object, snap.tracker)
        return (cfg.disturbance, cfg.object, cfg.tracker)

    # -- the screen and the cells ----------------------------------------------------------
    def open_campaign(self) -> None:
        app = self._app
        if self.campaign is None:
            app.notify(
                "No plan in the output folder: rovlock plan init DIR ...", severity="warning"
            )
            return
        if isinstance(app.screen, CampaignScreen):
            return
        try:
            state = self.campaign.refresh()
        except RecorderError as exc:
            app.notify(str(exc), severity="error", timeout=10)
            return

        def chosen(key: Key | None) -> None:
            if key is not None:
                self.choose_cell(key)

        app.push_screen(CampaignScreen(state, self.current_cell()), chosen)

    def choose_cell(self, key: Key) -> None:
        """The cell's tracker, object and series for the next lock (not while locked)."""
        app = self._app
        if app.main.state == LockState.LOCKED:
            app.notify("Stop the lock (s) before choosing another cell", severity="warning")
            return
        disturbance, obj, tracker = key
        current = self.current_cell()
        if current is not None and tracker != current[2]:
            app.engine_call("set_tracker", partial(app.engine.set_tracker, tracker))
        if current is None or (disturbance, obj) != (current[0], current[1]):
            app.engine_call(
                "set_experiment",
                partial(app.engine.set_experiment, object=obj, disturbance=disturbance),
            )
        app.notify(f"Next lock: {disturbance}-disturb-{obj}-{tracker}")

    # -- a run ----------------------------------------------------------------------------
    def campaign_lock_started(self) -> None:
        app = self._app
        if self.campaign is None:
            return
        snap = app.main.snapshot
        self.campaign.lock_started(snap)
        if app.simulator and snap is not None and snap.disturbance != "no":
            # the simulator's pushes start with the run, so that they follow the cues
            app.engine_call("restart_disturbance", app.engine.restart_disturbance)

    def campaign_poll(self, snap: EngineSnapshot) -> None:
        app = self._app
        camp = self.campaign
        if camp is None:
            return
        if camp.poll(snap) == "stop":
            app.engine_call("stop_lock", partial(app.engine.stop_lock, "planned"))
            app.notify("Planned duration reached: stopping (neutral first)")
        app.main.show_cue(camp.cue_text())
        if camp.finished:
            name, camp.finished = camp.finished, None
            self._card(name)

    def campaign_mark(self) -> bool:
        """``m`` during a run with a cued step: the step's mark event; False otherwise."""
        app = self._app
        got = self.campaign.mark_step() if self.campaign is not None else None
        if got is None:
            return False
        text, detail = got
        app.engine_call("mark", partial(app.engine.mark, text, **detail))
        app.notify(f"{text} ({float(detail['cue_to_key_s']):+.1f} s from the cue)")
        return True

    @work(thread=True, group="card")
    def _card(self, name: str) -> None:
        """Wait for the finished file, read its figures, then show the card."""
        camp = self.campaign
        assert camp is not None
        path = Path(camp.folder) / name
        deadline = time.monotonic() + FINISH_WAIT_S
        while not path.exists() and time.monotonic() < deadline:
            time.sleep(0.1)  # the writer finishes in its own thread; bounded
        try:
            card = run_card(path)
        except (RecorderError, OSError) as exc:
            self._app.call_from_thread(
                self._app.notify, f"{name}: no card ({exc})", severity="error"
            )
            return
        self._app.call_from_thread(self._show_card, card)

    def _show_card(self, card: RunCard) -> None:
        app = self._app
        self.card_shown += 1

        def answered(verdict: str | None) -> None:
            if verdict is None or self.campaign is None:
                return
            try:
                self.campaign.record_verdict(
                    card.file, verdict, ended=card.ended, marked=len(card.marked)
                )
            except RecorderError as exc:
                app.notify(f"verdict not saved: {exc}", severity="error", timeout=10)
                return
            nxt = self.campaign.next_cell
            more = f"; next cell {nxt.name}" if nxt is not None else "; campaign complete"
            app.notify(f"{card.file}: {verdict}{more}")
            current = self.current_cell()
            # the next cell is set for the next lock (the simulator's object is fixed)
            if nxt is not None and current is not None and nxt.key != current:
                if not app.simulator or nxt.object == current[1]:
                    self.choose_cell(nxt.key)

        app.push_screen(VerdictScreen(card), answered)
