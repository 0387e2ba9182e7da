"""Vehicle panel: what we are connected to, link, armed, mode, yaw, depth, heartbeat age,
and a warning line when the preflight check has a warn or fail item (``p`` lists them)."""

from __future__ import annotations

from rich.text import Text

from lockctl.engine.config import EngineSnapshot
from lockctl.tui.fmt import degrees, num
from lockctl.tui.widgets.snapshot_panel import SnapshotPanel


class VehiclePanel(SnapshotPanel):
    """Shows the vehicle half of an engine snapshot."""

    TITLE = "vehicle"

    @staticmethod
    def render_snapshot(snap: EngineSnapshot) -> Text:
        t = Text(no_wrap=True, overflow="ellipsis")
        t.append(snap.vehicle, style="bold")
        t.append("\n")
        link_ok = snap.link_ok
        age = snap.heartbeat_age_s
        t.append("link ")
        link_style = "bold green" if link_ok else "bold white on red"
        t.append("OK" if link_ok else "LOST", style=link_style)
        t.append(f"  hb {num(age, '.1f', ' s')}")
        t.append("\n")
        armed = snap.armed
        t.append("ARMED" if armed else "disarmed", style="bold yellow" if armed else "dim")
        t.append(f"  {snap.mode or '?'}")
        t.append("\n")
        t.append(f"yaw {degrees(snap.yaw)}  depth {num(snap.depth, '.2f', ' m')}")
        line = preflight_line(snap.preflight or ())
        if line is not None:
            t.append("\n")
            t.append_text(line)
        return t


#: the panel's text width (side column 36 less borders and padding)
LINE_WIDTH = 32


def preflight_line(items: tuple[tuple[str, str], ...]) -> Text | None:
    """``FAIL FS_PILOT_INPUT +2 (p)``: the preflight check's worst item, how many more are
    not ok, the key of the list; None when all are ok."""
    bad = [(n, s) for n, s in items if s != "ok"]
    if not bad:
        return None
    bad.sort(key=lambda item: item[1] != "fail")
    worst = bad[0][1]
    t = Text(worst.upper(), style="bold white on red" if worst == "fail" else "bold yellow")
    more = f" +{len(bad) - 1}" if len(bad) > 1 else ""
    rest = f" {bad[0][0]}{more}"
    t.append(rest + " (p)" if len(worst) + len(rest) + 4 <= LINE_WIDTH else rest)
    return t
