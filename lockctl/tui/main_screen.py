"""The main screen: camera, vehicle, lock, recording, deviations and commands.

Laid out for 80x24 first (camera 44x17 beside three panels of 36 columns, the
deviation/command strip below, the footer last) and grows with the terminal: the
camera takes the spare room.  It only shows snapshots and turns keys into
requests; the app sends those to the engine off the event loop.
"""

from __future__ import annotations

from typing import Any

from textual.app import ComposeResult
from textual.binding import Binding
from textual.containers import Horizontal, Vertical
from textual.screen import Screen
from textual.widgets import Footer

from lockctl.geometry import Box
from lockctl.tui.alert_bar import AlertBar
from lockctl.tui.camera_view import CameraView
from lockctl.tui.fmt import get
from lockctl.tui.graphics_view import make_camera_view
from lockctl.tui.lock_panel import LockPanel
from lockctl.tui.messages import BoxConfirmed
from lockctl.tui.recording_panel import RecordingPanel
from lockctl.tui.telemetry_panel import TelemetryPanel
from lockctl.tui.vehicle_panel import VehiclePanel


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
    ]

    def __init__(self, graphics: str = "halfblock", cell: tuple[int, int] = (10, 20)) -> None:
        super().__init__()
        self.snapshot: Any = None
        self.local_alerts: tuple[str, ...] = ()  # alerts of the UI itself (engine failed)
        # held directly, not queried: a snapshot landing during teardown finds them too
        self.alert_bar = AlertBar(id="alerts")
        self.camera: CameraView = make_camera_view(graphics, cell, id="camera")
        self.vehicle = VehiclePanel(id="vehicle")
        self.lock_panel = LockPanel(id="lock")
        self.recording = RecordingPanel(id="recording")
        self.telemetry = TelemetryPanel(id="telemetry")

    def compose(self) -> ComposeResult:
        yield self.alert_bar
        with Horizontal(id="body"):
            yield self.camera
            with Vertical(id="side"):
                yield self.vehicle
                yield self.lock_panel
                yield self.recording
        yield self.telemetry
        yield Footer()

    def on_mount(self) -> None:
        self.camera.focus()
        # after the first refresh: the panels are mounted by then, so snapshots can land
        self.call_after_refresh(self.app.main_mounted)  # type: ignore[attr-defined]

    # ------------------------------------------------------------------ showing
    def show(self, snap: Any) -> None:
        """One engine snapshot to every panel."""
        self.snapshot = snap
        self.vehicle.show(snap)
        self.lock_panel.show(snap)
        self.recording.show(snap)
        self.telemetry.show(snap)
        camera = self.camera
        if camera.frame_seq < 0:
            size = get(snap, "frame_size")
            if size and size[0] > 0 and size[1] > 0:
                camera.frame_size = (int(size[0]), int(size[1]))
        camera.set_boxes(_box(get(snap, "ref_box")), _box(get(snap, "box")))
        camera.set_video_counters(get(snap, "video_counters"))
        state = str(get(snap, "state", "idle"))
        camera.set_class(state == "locked", "-locked")
        camera.set_class(state == "lost", "-lost")
        self.show_alerts()

    def show_alerts(self) -> None:
        alerts = tuple(get(self.snapshot, "alerts", ()) or ()) + self.local_alerts
        self.alert_bar.show(alerts)

    @property
    def state(self) -> str:
        return str(get(self.snapshot, "state", "idle"))

    # ------------------------------------------------------------------ requests
    def on_box_confirmed(self, message: BoxConfirmed) -> None:
        message.stop()
        if self.state == "locked":
            self.notify("Already locked: press s to stop first", severity="warning")
            return
        self.app.request_lock(message.box)  # type: ignore[attr-defined]

    def action_stop_lock(self) -> None:
        if self.state not in ("locked", "lost"):
            self.notify("Not locked", severity="information")
            return
        self.app.engine_call("stop_lock")  # type: ignore[attr-defined]

    def action_arm(self) -> None:
        self.app.ask_arm(bool(get(self.snapshot, "armed", False)))  # type: ignore[attr-defined]

    def action_setup(self) -> None:
        if self.state == "locked":
            self.notify("Stop the lock (s) before changing the experiment", severity="warning")
            return
        self.app.open_setup()  # type: ignore[attr-defined]

    def action_gains(self) -> None:
        self.app.open_gains()  # type: ignore[attr-defined]

    def action_recordings(self) -> None:
        self.app.open_recordings()  # type: ignore[attr-defined]

    def action_mode(self) -> None:
        self.app.open_mode(str(get(self.snapshot, "mode", "")))  # type: ignore[attr-defined]

    def action_mark(self) -> None:
        self.app.mark()  # type: ignore[attr-defined]
