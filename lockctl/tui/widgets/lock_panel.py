"""Lock panel: tracker, state (idle, locked, coasting, lost), processed fps, latency."""

from __future__ import annotations

from rich.text import Text

from lockctl.core.lock_state import LockState
from lockctl.engine.config import EngineSnapshot
from lockctl.tui.fmt import num
from lockctl.tui.widgets.snapshot_panel import SnapshotPanel

STATE_STYLES = {
    LockState.IDLE: "bold",
    LockState.LOCKED: "bold black on green",
    LockState.LOST: "bold white on red",
    LockState.STOPPED: "dim",
}
COASTING_STYLE = "bold black on yellow"


class LockPanel(SnapshotPanel):
    """Shows the lock half of an engine snapshot."""

    TITLE = "lock"

    @staticmethod
    def render_snapshot(snap: EngineSnapshot) -> Text:
        t = Text(no_wrap=True, overflow="ellipsis")
        state = snap.state
        if snap.coasting:  # locked, but neutral: the coast policy's pause
            t.append(" COASTING ", style=COASTING_STYLE)
        else:
            t.append(f" {state.upper()} ", style=STATE_STYLES.get(state, "bold"))
        t.append("  tracker ")
        t.append(snap.tracker, style="bold cyan")
        t.append("\n")
        t.append(f"{num(snap.processed_fps, '.1f')} fps")
        t.append(f"  latency {num(snap.latency_ms, '.0f', ' ms')}")
        # object and disturbance are in the recording's name, one panel down: two lines
        # here keep the side column inside 14 rows, what 80x24 leaves under an alert
        return t
