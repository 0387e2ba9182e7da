"""The camera view's title shows the link's health from the snapshot's RTP counters."""

from __future__ import annotations

from lockctl.tui.widgets.camera_view import CameraView


def test_the_title_shows_lost_packets_and_damaged_frames() -> None:
    view = CameraView()
    view.set_video_counters({})  # not an RTP source: the plain title
    assert view.border_title == "camera"
    view.set_video_counters({"received": 990, "lost": 10, "damaged_units": 3})
    assert view.border_title == "camera · lost 10 (1.0%) · dmg 3"
    view.set_video_counters(None)
    assert view.border_title == "camera"
