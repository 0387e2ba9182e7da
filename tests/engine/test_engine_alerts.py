"""Every alert of the real Engine appears on its fault and clears when the fault is over
(the fake ArduSub and the fake H.264 RTP camera over loopback UDP; see alerts.py for the
owner of each).  ENGINE ERROR is shown appearing and clearing in test_engine.py
(test_an_error_inside_a_step_gives_neutral_and_the_loop_survives)."""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path

import pytest

from lockctl.core.control import NEUTRAL
from lockctl.engine import Alert, Engine, EngineConfig
from lockctl.errors import LockctlError
from lockctl.geometry import Box
from recorder.read.reader import open_recording
from recorder.records import EventRecord
from tests.support.wait import wait_until


def make_engine(fake, camera, tmp_path: Path) -> Engine:
    eng = Engine(EngineConfig(vehicle=fake.url, video=camera.url, out_dir=tmp_path, tracker="kcf"))
    eng.start(link_timeout_s=3)
    wait_until(lambda: eng.latest_frame() is not None, 5, "a decoded frame")
    return eng


def shown(eng: Engine, alert: Alert) -> bool:
    return any(a == alert.value or a.startswith(f"{alert.value}: ") for a in eng.snapshot().alerts)


def events(path: Path) -> list[str]:
    with open_recording(path) as rec:
        return [r.kind for r in rec.records(["/lock/event"]) if isinstance(r, EventRecord)]


def lock_and_cover(eng: Engine, camera, tries: int = 3) -> None:
    """Lock, let the tracker follow the target a few frames, cover it, and wait for the
    lock to end by TRACK LOST.

    The few frames matter: when legacy KCF's first update after its init is a blank frame
    it can go on saying ok (measured on this scene: 30 of 30 blank frames at the decoded
    grey of 37, 1 of 30 at 40), while after one update on the target it fails on the first
    blank frame (0 of 30).  Covered before the tracker's first update, the lock could hold
    a blank view (it did in CI: 150 blank frames, all ok).
    On a loaded machine another failsafe can end the lock first (VIDEO STALLED when no
    frame was decoded for 0.5 s): then uncover, relock, try again, and fail saying what
    ended each lock."""
    ended = []
    for _ in range(tries):
        camera.covered = False
        time.sleep(0.3)  # the lock starts on a frame that shows the target
        eng.start_lock(Box(*camera.box))
        wait_until(_stepped(eng, len(eng.timings_ns) + 3), 5, "three steps on the target")
        camera.covered = True
        at = _progress(eng, camera)
        deadline = time.monotonic() + 5
        while eng.state == "locked":
            if time.monotonic() > deadline:
                pytest.fail(
                    f"the covered lock did not end in 5 s: {at} -> {_progress(eng, camera)}"
                )
            time.sleep(0.01)
        if shown(eng, Alert.TRACK_LOST):
            return
        ended.append(eng.snapshot().alerts)
    pytest.fail(f"{tries} locks ended, none by TRACK LOST; alerts then: {ended}")


def _stepped(eng: Engine, steps: int) -> Callable[[], bool]:
    """The tracker has made ``steps`` steps (a fresh engine keeps all its timings), or the
    lock has ended."""
    return lambda: len(eng.timings_ns) >= steps or eng.state != "locked"


def _progress(eng: Engine, camera) -> str:
    """What the engine had done (for a failure message: which part stopped)."""
    snap, stats = eng.snapshot(), eng._stats
    alive = [t.name for t in eng._threads if t.is_alive()]
    return (
        f"camera sent {camera.frames}, engine received {stats.frames} and stepped "
        f"{stats.steps}, box {snap.box}, alerts {snap.alerts}, threads {alive}"
    )


def test_track_lost_shows_until_the_next_lock(fake, camera, tmp_path) -> None:
    eng = make_engine(fake, camera, tmp_path)
    try:
        lock_and_cover(eng, camera)
        camera.covered = False
        time.sleep(0.2)
        assert shown(eng, Alert.TRACK_LOST)  # the target is back, the lock is not
        eng.start_lock(Box(*camera.box))
        assert not shown(eng, Alert.TRACK_LOST) and eng.state == "locked"
    finally:
        eng.close()


def test_link_lost_shows_while_silent_and_each_loss_is_one_event(fake, camera, tmp_path) -> None:
    eng = make_engine(fake, camera, tmp_path)
    try:
        eng.start_lock(Box(*camera.box))
        for _ in range(2):  # the first loss fails the lock, the second comes while lost
            fake.mute = True
            wait_until(lambda: shown(eng, Alert.LINK_LOST), 3.5, "LINK LOST")
            assert eng.state == "lost"
            fake.mute = False
            wait_until(lambda: not shown(eng, Alert.LINK_LOST), 3, "LINK LOST cleared")
        eng.stop_lock()
    finally:
        eng.close()
    kinds = events(tmp_path / "no-disturb-s-kcf.mcap")
    assert kinds.count("link_lost") == 2 and kinds.count("link_restored") == 2, kinds


def test_video_stalled_shows_while_no_frame_comes(fake, camera, tmp_path) -> None:
    eng = make_engine(fake, camera, tmp_path)
    try:
        camera.paused = True
        wait_until(lambda: shown(eng, Alert.VIDEO_STALLED), 3, "VIDEO STALLED")
        camera.paused = False
        wait_until(lambda: not shown(eng, Alert.VIDEO_STALLED), 3, "VIDEO STALLED cleared")
    finally:
        eng.close()


def test_video_error_shows_until_the_next_decoded_frame(fake, camera, tmp_path) -> None:
    """A read that raises (a camera unplugged for a moment): the RTP source swallows its
    socket errors, so the fault is injected into the real source's read, once."""
    eng = make_engine(fake, camera, tmp_path)
    source = eng.source
    assert source is not None
    real_read, failed = source.read, []

    def read_once_failing(timeout_s: float):
        if not failed:
            failed.append(1)
            raise OSError("camera unplugged")
        return real_read(timeout_s)

    try:
        camera.paused = True
        time.sleep(0.3)  # no frame may clear the alert before the test has seen it
        source.read = read_once_failing  # type: ignore[method-assign]
        wait_until(lambda: shown(eng, Alert.VIDEO_ERROR), 3, "VIDEO ERROR")
        assert "VIDEO ERROR: camera unplugged" in eng.snapshot().alerts
        camera.paused = False
        wait_until(lambda: not shown(eng, Alert.VIDEO_ERROR), 3, "VIDEO ERROR cleared")
    finally:
        eng.close()


def test_disk_error_shows_until_a_recording_opens_again(fake, camera, tmp_path) -> None:
    eng = make_engine(fake, camera, tmp_path)
    try:
        eng.start_lock(Box(*camera.box))
        (tmp_path / "no-disturb-s-kcf.mcap.part").unlink()  # the file vanishes under the writer
        wait_until(lambda: shown(eng, Alert.DISK_ERROR), 5, "DISK ERROR")
        assert eng.state == "lost"
        eng.start_lock(Box(*camera.box))  # the disk works: the next lock records
        assert not shown(eng, Alert.DISK_ERROR)
        wait_until(lambda: eng.snapshot().rec_frames > 5, 5, "frames recorded")
        eng.stop_lock()
        assert not shown(eng, Alert.DISK_ERROR)
    finally:
        eng.close()
    assert eng.recording is not None and eng.recording.final is not None


def test_disarm_failed_shows_until_a_disarm_succeeds(fake, camera, tmp_path) -> None:
    eng = make_engine(fake, camera, tmp_path)
    try:
        eng.arm()
        fake.refuse_disarm = True
        eng.estop()
        assert shown(eng, Alert.DISARM_FAILED) and fake.armed
        try:
            eng.disarm()  # refused again: the alert stays
        except LockctlError:
            pass
        assert shown(eng, Alert.DISARM_FAILED)
        fake.refuse_disarm = False
        eng.disarm()
        assert not shown(eng, Alert.DISARM_FAILED) and not fake.armed
    finally:
        eng.close()
    assert fake.manual[-1][1] == NEUTRAL


def test_other_gcs_shows_until_it_is_quiet(fake, camera, tmp_path) -> None:
    eng = make_engine(fake, camera, tmp_path)
    try:
        fake.forward_other_pilot()
        wait_until(lambda: shown(eng, Alert.OTHER_GCS), 3, "OTHER GCS")
        t = time.monotonic()
        wait_until(lambda: not shown(eng, Alert.OTHER_GCS), 7, "OTHER GCS cleared")
        assert time.monotonic() - t > 3  # after the quiet period, not at once
    finally:
        eng.close()
