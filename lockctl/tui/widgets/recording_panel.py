"""Recording panel: the acquisition name to be (or being) written, duration, size, frames."""

from __future__ import annotations

from rich.text import Text

from lockctl.core.lock_state import LockState
from lockctl.engine.config import EngineSnapshot
from lockctl.tui.fmt import duration, size_bytes
from lockctl.tui.widgets.snapshot_panel import SnapshotPanel


class RecordingPanel(SnapshotPanel):
    """Shows the recorder half of an engine snapshot."""

    TITLE = "recording"

    @staticmethod
    def render_snapshot(snap: EngineSnapshot) -> Text:
        t = Text(no_wrap=True, overflow="ellipsis")
        state = snap.state
        recording = state in (LockState.LOCKED, LockState.LOST)
        name = snap.recording or "–"
        if recording:
            t.append(" ● REC ", style="bold white on red")
            t.append(" ")
        else:
            t.append("next ", style="dim")
        t.append(str(name), style="bold")
        t.append("\n")
        drops = snap.rec_drops
        t.append(f"{duration(snap.rec_duration_s)}  ")
        t.append(f"{size_bytes(snap.rec_bytes)}  ")
        t.append(f"{snap.rec_frames} fr  ")
        t.append(f"{drops} drops", style="bold red" if drops else "")
        return t
