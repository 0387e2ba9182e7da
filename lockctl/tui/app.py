"""The Textual app of ``rovlock live``: drives and observes a lockctl Engine.

The UI never owns the control loop.  The engine runs its own threads; this app
  - polls ``engine.snapshot()`` with a timer (cheap, thread-safe by contract),
  - receives frames from a thread worker that posts FrameReady (can_replace, so a
    busy event loop only ever draws the newest frame) at the camera view's own
    modest rate,
  - sends every request through one ordered command thread, so a slow call never
    blocks the screen and start/stop can never be reordered,
  - except the e-stop, which gets its own thread at once and never queues behind
    anything.
``q`` closes the engine (neutral, then the recording finished) before the app
exits; unmounting closes it again as a safety net (close is idempotent).
"""

from __future__ import annotations

import queue
import threading
from collections.abc import Callable
from functools import partial
from pathlib import Path
from typing import Any

from textual import work
from textual.app import App
from textual.binding import Binding

from lockctl.core.control import Gains
from lockctl.engine.api import EngineAPI
from lockctl.engine.config import EngineConfig
from lockctl.geometry import Box
from lockctl.tui.campaign import CampaignDriver
from lockctl.tui.campaign_app import CampaignMixin
from lockctl.tui.graphics import DEFAULT_CELL, Detection
from lockctl.tui.graphics import detect as detect_graphics
from lockctl.tui.messages import CommandDone, EngineFailed, EngineStarted, FrameReady
from lockctl.tui.screens.confirm import ConfirmScreen
from lockctl.tui.screens.gains import GainsScreen
from lockctl.tui.screens.help import HelpScreen
from lockctl.tui.screens.main import MainScreen
from lockctl.tui.screens.mode import ModeScreen
from lockctl.tui.screens.preflight import PreflightScreen, field
from lockctl.tui.screens.recordings import RecordingsScreen
from lockctl.tui.screens.setup import Experiment, SetupScreen

CAMERA_FPS = 10.0  # the view's own rate: plenty to aim a box, light over SSH
POLL_HZ = 10.0
HALFBLOCK = Detection("halfblock", DEFAULT_CELL, "default")


class RovlockApp(CampaignMixin, App[int]):
    CSS_PATH = "rovlock.tcss"
    TITLE = "rovlock live"
    ENABLE_COMMAND_PALETTE = False
    BINDINGS = [
        # priority: the e-stop wins over every screen and every focused widget
        Binding("space", "estop", "E-STOP", priority=True),
        Binding("question_mark", "help", "Help"),
        Binding("p", "preflight", "Preflight", show=False),
        Binding("q", "quit", "Quit"),
        Binding("ctrl+q,ctrl+c", "quit", "Quit", show=False, priority=True),
    ]

    def __init__(
        self,
        config: EngineConfig,
        engine: EngineAPI,
        *,
        camera_fps: float = CAMERA_FPS,
        poll_hz: float = POLL_HZ,
        graphics: Detection = HALFBLOCK,
        campaign_duration_s: float | None = None,
        campaign_timing: dict[str, float] | None = None,
    ) -> None:
        super().__init__()
        #: the campaign when the output folder has a plan (lockctl/tui/campaign.py);
        #: ``campaign_duration_s`` shortens its planned runs, ``campaign_timing`` its
        #: schedule (tests)
        self.campaign = CampaignDriver.for_folder(
            Path(config.out_dir), duration_s=campaign_duration_s, timing=campaign_timing
        )
        self.card_shown = 0
        self.config = config
        self.engine = engine
        self.camera_fps = camera_fps
        self.poll_hz = poll_hz
        self.graphics = graphics  # the camera view's picture: kitty, sixel or halfblock
        self.main = MainScreen(graphics.mode, graphics.cell)
        self.started = False
        self.closing = False
        self.closed = False
        self.marks = 0
        self._stop = threading.Event()
        #: (label, the engine call) in order; None ends the command thread
        self._commands: queue.Queue[tuple[str, Callable[[], None]] | None] = queue.Queue()

    @property
    def simulator(self) -> bool:
        return self.config.vehicle == "sim"

    @property
    def out_dir(self) -> Path:
        return Path(self.config.out_dir)

    # ------------------------------------------------------------------ lifecycle
    def get_default_screen(self) -> MainScreen:
        return self.main

    def main_mounted(self) -> None:
        """The main screen is up: now the engine may start and feed it."""
        self._start_engine()

    @work(thread=True, group="start")
    def _start_engine(self) -> None:
        try:
            self.engine.start()
        except Exception as exc:  # noqa: BLE001 - shown on screen, the app stays up
            self.post_message(EngineFailed(f"{type(exc).__name__}: {exc}"))
            return
        self.post_message(EngineStarted())

    def on_engine_started(self, message: EngineStarted) -> None:
        self.started = True
        self.set_interval(1.0 / self.poll_hz, self.poll)
        self.poll()
        self._frame_feed()
        self._command_loop()

    def on_engine_failed(self, message: EngineFailed) -> None:
        self.main.local_alerts = (f"ENGINE: {message.error}",)
        self.main.show_alerts()
        self.main.camera.set_message("engine not running", message.error)

    def poll(self) -> None:
        if self.closed:
            return
        try:
            snap = self.engine.snapshot()
        except Exception as exc:  # noqa: BLE001 - a broken engine is an alert, not a crash
            self.main.local_alerts = (f"ENGINE: snapshot failed: {exc}",)
            self.main.show_alerts()
            return
        self.main.show(snap)
        self.campaign_poll(snap)

    @work(thread=True, group="frames")
    def _frame_feed(self) -> None:
        """Posts the newest frame at the camera rate; skips frames it has shown."""
        period = 1.0 / self.camera_fps
        last = None
        camera = self.main.camera
        while not self._stop.is_set():
            got = self.engine.latest_frame()
            if got is not None and got[0] != last:
                last = got[0]
                camera.post_message(FrameReady(got[0], got[1]))
            self._stop.wait(period)  # pacing, not logic: the loop ends on _stop

    @work(thread=True, group="commands")
    def _command_loop(self) -> None:
        while True:
            item = self._commands.get()
            if item is None:
                return
            label, call = item
            self.post_message(CommandDone(label, self._call(call)))

    @staticmethod
    def _call(call: Callable[[], None]) -> str:
        try:
            call()
        except Exception as exc:  # noqa: BLE001 - every failure is shown, one line
            return str(exc) or type(exc).__name__
        return ""

    def engine_call(self, label: str, call: Callable[[], None]) -> None:
        """Queue one engine request (``call``, e.g. ``partial(engine.start_lock, box)``);
        the answer comes back as CommandDone(label, error)."""
        if self.closing:
            return
        if not self.started:
            self.notify("The engine is not running", severity="error")
            return
        self._commands.put((label, call))

    def on_command_done(self, message: CommandDone) -> None:
        if message.error:
            self.notify(f"{message.action}: {message.error}", severity="error", timeout=8)
            return
        if message.action == "start_lock":
            self.main.camera.draft = None
            self.main.camera.refresh()
            self.campaign_lock_started()
        done = {
            "stop_lock": "Lock stopped: neutral, recording finished",
            "arm": "Armed",
            "disarm": "Disarmed",
            "set_gains": "Gains applied (recorded)",
            "set_mode": "Mode changed",
        }
        if message.action in done:
            self.notify(done[message.action])
        self.poll()

    # ------------------------------------------------------------------ safety
    def action_estop(self) -> None:
        self._estop()
        dropped = self._drop_pending()
        extra = f"; {dropped} pending request(s) dropped" if dropped else ""
        self.notify(f"E-STOP: neutral thrust and disarm{extra}", severity="error", timeout=6)

    def _drop_pending(self) -> int:
        """Forget queued requests: a lock asked for just before the e-stop must not follow it."""
        dropped = 0
        while True:
            try:
                item = self._commands.get_nowait()
            except queue.Empty:
                return dropped
            if item is None:  # the shutdown marker stays
                self._commands.put(None)
                return dropped
            dropped += 1

    @work(thread=True, group="estop")
    def _estop(self) -> None:
        self.post_message(CommandDone("estop", self._call(self.engine.estop)))

    async def action_quit(self) -> None:
        if self.closing:
            return
        self.closing = True
        self.main.camera.set_message("closing: neutral thrust, finishing the recording...")
        self._close_then_exit()

    @work(thread=True, group="close")
    def _close_then_exit(self) -> None:
        self._close_engine()
        self.call_from_thread(self.exit, 0)

    def _close_engine(self) -> None:
        self._stop.set()
        self._commands.put(None)
        if not self.closed:
            try:
                self.engine.close()
            finally:
                self.closed = True

    def on_unmount(self) -> None:
        self._close_engine()  # safety net for every other way out; close() is idempotent

    # ------------------------------------------------------------------ requests
    def request_lock(self, box: Box) -> None:
        self.engine_call("start_lock", partial(self.engine.start_lock, box))

    def preflight_checks(self) -> list[Any]:
        """The engine's preflight checklist now ([] before it connected)."""
        pf = self.engine.preflight  # lockctl.link.preflight.Preflight
        try:
            return list(pf.checks()) if pf is not None else []
        except Exception:  # noqa: BLE001 - a checklist that cannot be read is shown as none
            return []

    def action_preflight(self) -> None:
        if not isinstance(self.screen, PreflightScreen):
            self.push_screen(PreflightScreen(self.preflight_checks()))

    def ask_arm(self, armed: bool) -> None:
        if not self.started or self.closing or self.closed:
            # no engine (it failed to start, or has not yet, or is closing): there is no
            # link to arm over, so nothing is offered
            self.notify("The engine is not running: nothing to arm", severity="error")
            return
        question = (
            "Disarm the vehicle?"
            if armed
            else "Arm the vehicle?\nThe thrusters may spin as soon as it is locked."
        )
        bad = [c for c in self.preflight_checks() if field(c, "status") != "ok"]
        if bad and not armed:  # shown before arming: what a dead topside would leave on
            fail = any(field(c, "status") == "fail" for c in bad)
            question += "\n\nPREFLIGHT " + ("FAIL" if fail else "WARN") + " (p lists all):"
            # in full: the fails and how long a stale thrust lasts; the other warns by name,
            # so the question still fits 80x24 with its buttons
            full = [
                c
                for c in bad
                if field(c, "status") == "fail" or field(c, "name") == "FS_PILOT_TIMEOUT"
            ]
            for c in sorted(full, key=lambda c: field(c, "status") != "fail"):
                question += f"\n- {field(c, 'status')} {field(c, 'name')}: {field(c, 'why')}"
            if rest := [str(field(c, "name")) for c in bad if c not in full]:
                question += f"\n- warn: {', '.join(rest)}"

        def answered(yes: bool | None) -> None:
            if yes:
                if armed:
                    self.engine_call("disarm", self.engine.disarm)
                else:
                    self.engine_call("arm", self.engine.arm)

        self.push_screen(ConfirmScreen(question), answered)

    def open_setup(self) -> None:
        snap = self.main.snapshot
        current = Experiment(
            snap.tracker if snap is not None else self.config.tracker,
            snap.object if snap is not None else self.config.object,
            snap.disturbance if snap is not None else self.config.disturbance,
        )

        def chosen(result: Experiment | None) -> None:
            if result is None:
                return
            if result.tracker != current.tracker:
                self.engine_call("set_tracker", partial(self.engine.set_tracker, result.tracker))
            if (result.object, result.disturbance) != (current.object, current.disturbance):
                self.engine_call(
                    "set_experiment",
                    partial(
                        self.engine.set_experiment,
                        object=result.object,
                        disturbance=result.disturbance,
                    ),
                )

        self.push_screen(SetupScreen(current, simulator=self.simulator), chosen)

    def open_gains(self) -> None:
        snap = self.main.snapshot
        gains: Gains | None = snap.gains if snap is not None else self.config.gains
        if gains is None:
            self.notify("No gains known yet", severity="warning")
            return

        def edited(new: Gains | None) -> None:
            if new is not None:
                self.engine_call("set_gains", partial(self.engine.set_gains, new))

        self.push_screen(GainsScreen(gains), edited)

    def open_mode(self, current: str) -> None:
        def chosen(mode: str | None) -> None:
            if mode is not None and mode != current:
                self.engine_call("set_mode", partial(self.engine.set_mode, mode))

        self.push_screen(ModeScreen(current), chosen)

    def open_recordings(self) -> None:
        self.push_screen(RecordingsScreen(self.out_dir))

    def mark(self) -> None:
        if self.campaign_mark():  # a cued step of the protocol, named in the recording
            return
        self.marks += 1
        self.engine_call("mark", partial(self.engine.mark, f"operator mark {self.marks}"))
        self.notify(f"Mark {self.marks} recorded")

    def action_help(self) -> None:
        if not isinstance(self.screen, HelpScreen):
            self.push_screen(HelpScreen())


def make_app(
    config: EngineConfig,
    *,
    engine: EngineAPI | None = None,
    graphics: str = "halfblock",
    **options: Any,
) -> RovlockApp:
    """The app for ``config`` (an EngineConfig); ``engine`` defaults to a real Engine.

    The CLI and the tests build the app here, so they run the same thing; tests
    pass a fake engine implementing the same API.  ``graphics`` (auto, kitty,
    sixel, halfblock) is resolved here, before Textual owns the terminal: auto
    asks the terminal (lockctl.tui.graphics), so call this before ``run()``.
    """
    detection = detect_graphics(graphics)
    if engine is None:
        from lockctl.engine import Engine

        engine = Engine(config)
    return RovlockApp(config, engine, graphics=detection, **options)
