"""The main screen: camera, vehicle, lock, recording, deviations and commands.

Laid out for 80x24 first (camera 44x17 beside three panels of 36 columns, the
deviation/command strip below, the footer last) and grows with the terminal: the
camera takes the spare room.  It only shows snapshots and turns keys into
requests; the app sends those to the engine off the event loop.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, cast

from textual.app import ComposeResult
from textual.binding import Binding
from textual.containers import Horizontal, Vertical
from textual.screen import Screen
from textual.widgets import Footer, Static

from lockctl.core.lock_state import LockState
from lockctl.engine.config import EngineSnapshot
from lockctl.geometry import Box
from lockctl.tui.messages import BoxConfirmed
from lockctl.tui.widgets.alert_bar import AlertBar
from lockctl.tui.widgets.camera_view import CameraView
from lockctl.tui.widgets.graphics_view import make_camera_view
from lockctl.tui.widgets.lock_panel import LockPanel
from lockctl.tui.widgets.recording_panel import RecordingPanel
from lockctl.tui.widgets.telemetry_panel import TelemetryPanel
from lockctl.tui.widgets.vehicle_panel import VehiclePanel

if TYPE_CHECKING:  # the app imports this screen: typed here once, not imported at run
    from lockctl.tui.app import RovlockApp


def _box(value: Any) -> Box | None:
    return Box(*value) if value is not None else None


class MainScreen(Screen[None]):
    BINDINGS = [
        Binding("s", "stop_lock", "Stop"),
        Binding("a", "arm", "Arm"),
        Binding("t", "setup", "Setup"),
        Binding("g", "gains", "Gains"),
        Binding("r", "recordings", "Recs", show=False),
        Binding("m", "mark", "Mark", show=False),
        Binding("o", "mode", "Mode", show=False),
        Binding("n", "campaign", "Plan"),  # shown only with a plan (check_action)
    ]

    def __init__(self, graphics: str = "halfblock", cell: tuple[int, int] = (10, 20)) -> None:
        super().__init__()
        self.snapshot: EngineSnapshot | None = None
        self.local_alerts: tuple[str, ...] = ()  # alerts of the UI itself (engine failed)
        # held directly, not queried: a snapshot landing during teardown finds them too
        self.alert_bar = AlertBar(id="alerts")
        self.camera: CameraView = make_camera_view(graphics, cell, id="camera")
        self.vehicle = VehiclePanel(id="vehicle")
        self.lock_panel = LockPanel(id="lock")
        self.recording = RecordingPanel(id="recording")
        self.telemetry = TelemetryPanel(id="telemetry")
        self.cue = Static("", id="cue", markup=False)  # a campaign run's clock and cue
        self.cue_text = ""

    def compose(self) -> ComposeResult:
        yield self.alert_bar
        with Horizontal(id="body"):
            yield self.camera
            with Vertical(id="side"):
                yield self.vehicle
                yield self.lock_panel
                yield self.recording
        yield self.telemetry
        yield self.cue
        yield Footer()

    def on_mount(self) -> None:
        self.camera.focus()
        # after the first refresh: the panels are mounted by then, so snapshots can land
        self.call_after_refresh(self.rovlock.main_mounted)

    # ------------------------------------------------------------------ showing
    @property
    def rovlock(self) -> RovlockApp:
        """The app, typed once (posting's pattern: ``cast`` where a screen needs it)."""
        return cast("RovlockApp", self.app)

    def show(self, snap: EngineSnapshot) -> None:
        """One engine snapshot to every panel."""
        self.snapshot = snap
        self.vehicle.show(snap)
        self.lock_panel.show(snap)
        self.recording.show(snap)
        self.telemetry.show(snap)
        camera = self.camera
        if camera.frame_seq < 0:
            size = snap.frame_size
            if size[0] > 0 and size[1] > 0:
                camera.frame_size = (int(size[0]), int(size[1]))
        camera.set_boxes(_box(snap.ref_box), _box(snap.box))
        camera.set_video_counters(snap.video_counters)
        state = snap.state
        camera.set_class(state == LockState.LOCKED, "-locked")
        camera.set_class(state == LockState.LOST, "-lost")
        self.show_alerts()

    def show_cue(self, text: str) -> None:
        if text != self.cue_text:
            self.cue_text = text
            self.cue.update(text)
        self.cue.set_class(bool(text), "-on")
        self.cue.set_class("NOW:" in text, "-now")

    def check_action(self, action: str, parameters: tuple[object, ...]) -> bool | None:
        if action == "campaign":  # the footer shows Plan only where there is a plan
            return self.rovlock.campaign is not None
        return True

    def show_alerts(self) -> None:
        snap = self.snapshot
        alerts = (snap.alerts if snap is not None else ()) + self.local_alerts
        self.alert_bar.show(alerts)

    @property
    def state(self) -> LockState:
        return self.snapshot.state if self.snapshot is not None else LockState.IDLE

    # ------------------------------------------------------------------ requests
    def on_box_confirmed(self, message: BoxConfirmed) -> None:
        message.stop()
        if self.state == LockState.LOCKED:
            self.notify("Already locked: press s to stop first", severity="warning")
            return
        self.rovlock.request_lock(message.box)

    def action_stop_lock(self) -> None:
        if self.state not in (LockState.LOCKED, LockState.LOST):
            self.notify("Not locked", severity="information")
            return
        app = self.rovlock
        app.engine_call("stop_lock", app.engine.stop_lock)

    def action_arm(self) -> None:
        self.rovlock.ask_arm(self.snapshot is not None and self.snapshot.armed)

    def action_setup(self) -> None:
        if self.state == LockState.LOCKED:
            self.notify("Stop the lock (s) before changing the experiment", severity="warning")
            return
        self.rovlock.open_setup()

    def action_gains(self) -> None:
        self.rovlock.open_gains()

    def action_recordings(self) -> None:
        self.rovlock.open_recordings()

    def action_mode(self) -> None:
        self.rovlock.open_mode(self.snapshot.mode if self.snapshot is not None else "")

    def action_campaign(self) -> None:
        self.rovlock.open_campaign()

    def action_mark(self) -> None:
        self.rovlock.mark()
