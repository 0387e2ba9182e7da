"""The threaded Engine against the fake ArduSub and a fake H.264 RTP camera (loopback UDP).

Every assertion on thrust is on the MANUAL_CONTROL the fake vehicle received.
"""

from __future__ import annotations

import time
from pathlib import Path

import pytest

from lockctl.core.control import NEUTRAL
from lockctl.engine import Engine, EngineConfig
from lockctl.errors import LockctlError
from lockctl.geometry import Box
from recorder.read.reader import open_recording
from recorder.records import CommandRecord, EventRecord, FrameRecord, TrackRecord
from tests.support.wait import wait_until


def make_engine(fake, camera, tmp_path: Path, **kw) -> Engine:
    cfg = EngineConfig(
        vehicle=fake.url, video=camera.url, out_dir=tmp_path, tracker=kw.pop("tracker", "kcf"), **kw
    )
    eng = Engine(cfg)
    eng.start(link_timeout_s=3)
    wait_until(lambda: eng.latest_frame() is not None, 5, "a decoded frame")
    return eng


def thrusting(fake) -> bool:
    return any(cmd != NEUTRAL for _, cmd in fake.manual[-5:])


def lock_and_push(eng: Engine, fake, camera) -> None:
    eng.start_lock(Box(*camera.box))
    camera.offset = (12, 6)
    wait_until(lambda: thrusting(fake), 3, "thrust while locked")


def only_neutral_after(fake, t: float) -> bool:
    later = [cmd for ts, cmd in fake.manual if ts > t]
    return bool(later) and all(cmd == NEUTRAL for cmd in later)


def assert_stop_at_last_frame(path: Path, kind: str, reason: str | None = None) -> None:
    """The stop is recorded at the newest frame's seq (not -1), and replay ends the lock
    segment there by seq, not by comparing the event's wall-clock stamp with frame stamps."""
    import json

    from replay.source import load_session

    with open_recording(path) as rec:
        records = list(rec.records(["/camera/video", "/lock/track", "/lock/event"]))
    frames = [r.seq for r in records if isinstance(r, FrameRecord)]
    tracks = [r.frame_seq for r in records if isinstance(r, TrackRecord)]
    stops = [r for r in records if isinstance(r, EventRecord) and r.kind == kind]
    assert len(stops) == 1, [r.kind for r in records if isinstance(r, EventRecord)]
    stop = stops[0]
    if reason is not None:
        assert json.loads(stop.detail)["reason"] == reason
    # no later than one frame the video thread had decoded but not yet handed to the file
    assert tracks and max(tracks) <= stop.frame_seq <= frames[-1] + 1
    seg = load_session(path).segments[-1]
    assert seg.end_seq == stop.frame_seq + 1 and seg.end_stamp is None


def test_neutral_flows_at_start_and_a_locked_session_is_recorded(fake, camera, tmp_path) -> None:
    eng = make_engine(fake, camera, tmp_path)
    try:
        n0 = len(fake.manual)
        wait_until(lambda: len(fake.manual) > n0 + 5, 2, "neutral MANUAL_CONTROL before any lock")
        assert all(cmd == NEUTRAL for _, cmd in fake.manual)
        assert eng.snapshot().state == "idle"
        lock_and_push(eng, fake, camera)

        def followed() -> bool:  # the target has drifted 12 px and the tracker followed
            snap = eng.snapshot()
            return snap.rec_frames > 40 and abs(snap.deviation.dx + 12) <= 2

        # bounded by time, not by a frame count: on a loaded machine fewer frames get stepped
        wait_until(followed, 5, "40 recorded frames and the drift followed")
        snap = eng.snapshot()
        assert snap.state == "locked" and snap.recording == "no-disturb-s-kcf.mcap"
        assert snap.deviation.dx == pytest.approx(-12, abs=2) and snap.command.y > 0
        eng.mark("operator note")
        from dataclasses import replace

        from lockctl.core.control import AxisGains

        eng.set_gains(replace(eng.config.gains, y=AxisGains(8.0, 0.0)))
        wait_until(lambda: eng.snapshot().command.y > 75, 3, "the new sway gain at work")
        eng.stop_lock()
        t_stop = time.monotonic()
        assert eng.snapshot().state == "idle"
        wait_until(lambda: only_neutral_after(fake, t_stop + 0.05), 2, "neutral after stop")
    finally:
        eng.close()
    path = tmp_path / "no-disturb-s-kcf.mcap"
    assert path.exists() and not (tmp_path / "no-disturb-s-kcf.mcap.part").exists()
    with open_recording(path) as rec:
        meta = rec.metadata
        assert meta["acquisition"]["name"] == path.name
        assert meta["vehicle"]["params"]["FS_PILOT_TIMEOUT"] == 3.0
        assert meta["vehicle"]["params"]["JS_GAIN"] == 0.5
        assert meta["tracker"]["name"] == "kcf" and meta["video"]["format"] == "h264"
        records = list(rec.records())
    frames = [r for r in records if isinstance(r, FrameRecord)]
    tracks = [r for r in records if isinstance(r, TrackRecord)]
    kinds = [r.kind for r in records if isinstance(r, EventRecord)]
    assert "lock_start" in kinds and "mark" in kinds and kinds.count("lock_stop") == 1
    assert "gains_changed" in kinds and meta["gains"]["y"] == {"kp": 2.5, "ki": 0.3}
    assert frames[0].data.find(b"\x00\x00\x00\x01\x67") >= 0  # starts with SPS: decodable
    seqs = [f.seq for f in frames]
    assert seqs == list(range(seqs[0], seqs[0] + len(seqs)))  # every frame, in order
    assert {t.frame_seq for t in tracks} <= set(seqs) and len(tracks) > 10
    # rosbags reads the file as it is
    from rosbags.highlevel import AnyReader

    with AnyReader([path]) as reader:
        topics = {c.topic for c in reader.connections}
    assert {"/camera/video", "/lock/track", "/lock/command", "/vehicle/imu"} <= topics
    assert_stop_at_last_frame(path, "lock_stop", "operator")


def test_covering_the_target_gives_neutral_within_one_frame(fake, camera, tmp_path) -> None:
    eng = make_engine(fake, camera, tmp_path)
    try:
        lock_and_push(eng, fake, camera)
        camera.covered = True
        t_cover = time.monotonic()
        wait_until(lambda: "TRACK LOST" in eng.snapshot().alerts, 3, "TRACK LOST")
        assert eng.state == "lost"
        # one frame (33 ms) plus the encoder/UDP path, then only neutral
        wait_until(lambda: only_neutral_after(fake, t_cover + 0.1), 2, "only neutral")
        camera.covered = False
        time.sleep(0.3)  # the target is back: still no thrust until the operator locks again
        assert only_neutral_after(fake, t_cover + 0.1)
    finally:
        eng.close()
    with open_recording(tmp_path / "no-disturb-s-kcf.mcap") as rec:
        records = list(rec.records())
    lost = next(r for r in records if isinstance(r, TrackRecord) and not r.ok)
    cmd = next(r for r in records if isinstance(r, CommandRecord) and r.frame_seq == lost.frame_seq)
    assert cmd.neutral and cmd.state == "lost"
    assert any(isinstance(r, EventRecord) and r.kind == "track_lost" for r in records)


def test_link_lost_sends_only_neutral_within_2_5_s(fake, camera, tmp_path) -> None:
    eng = make_engine(fake, camera, tmp_path)
    try:
        lock_and_push(eng, fake, camera)
        fake.mute = True  # the vehicle goes silent; we still hear what the engine sends
        t_mute = time.monotonic()
        wait_until(lambda: "LINK LOST" in eng.snapshot().alerts, 3.5, "LINK LOST")
        assert eng.state == "lost"
        wait_until(lambda: only_neutral_after(fake, t_mute + 2.5), 4, "only neutral after 2.5 s")
    finally:
        eng.close()


def test_video_stall_sends_neutral(fake, camera, tmp_path) -> None:
    eng = make_engine(fake, camera, tmp_path)
    try:
        lock_and_push(eng, fake, camera)
        camera.paused = True
        t_pause = time.monotonic()
        wait_until(lambda: eng.state == "lost", 2, "lost on video stall")
        assert "VIDEO STALLED" in eng.snapshot().alerts
        assert time.monotonic() - t_pause < 1.5
        wait_until(lambda: only_neutral_after(fake, t_pause + 0.7), 2, "only neutral")
    finally:
        eng.close()


@pytest.mark.parametrize("exit_path", ["estop", "close", "relock_bad_box"])
def test_every_exit_path_ends_on_neutral(fake, camera, tmp_path, exit_path) -> None:
    eng = make_engine(fake, camera, tmp_path)
    try:
        eng.arm()
        assert fake.armed
        lock_and_push(eng, fake, camera)
        if exit_path == "estop":
            eng.estop()
            assert not fake.armed and eng.state == "stopped"
        elif exit_path == "relock_bad_box":
            with pytest.raises(LockctlError):
                eng.start_lock(Box(300, 200, 100, 100))  # outside the 320x240 frame
            assert eng.state != "locked"
        t = time.monotonic()
        if exit_path != "close":
            wait_until(lambda: only_neutral_after(fake, t + 0.05), 2, "only neutral")
    finally:
        eng.close()
    assert fake.manual[-1][1] == NEUTRAL
    files = sorted(p.name for p in tmp_path.iterdir())
    assert files and not any(n.endswith(".part") for n in files)
    kind, reason = {
        "estop": ("estop", None),
        "close": ("lock_stop", "shutdown"),
        "relock_bad_box": ("lock_stop", "relock"),
    }[exit_path]
    assert_stop_at_last_frame(tmp_path / "no-disturb-s-kcf.mcap", kind, reason)


def test_bad_input_is_one_line_and_no_thrust(fake, camera, tmp_path) -> None:
    for kw, match in (
        ({"tracker": "nope"}, "unknown tracker"),
        ({"vehicle": "http://x"}, "malformed vehicle URL"),
        ({"tracker": "truth"}, "simulator"),
        ({"video": "rtp://x:y"}, "malformed video URL"),
        ({"object": "Bad-Name"}, "object"),
    ):
        cfg = {"vehicle": fake.url, "video": camera.url, "out_dir": tmp_path, **kw}
        with pytest.raises(LockctlError, match=match):
            Engine(EngineConfig(**cfg))
    eng = make_engine(fake, camera, tmp_path)
    try:
        camera.offset = (10, 0)  # a target that drifts: a lock would thrust
        with pytest.raises(LockctlError, match="not inside"):
            eng.start_lock(Box(-10, 0, 50, 50))
        n = len(fake.manual)
        wait_until(lambda: len(fake.manual) > n + 10, 2, "10 more commands")
        assert eng.state == "idle" and list(tmp_path.iterdir()) == []
        assert all(cmd == NEUTRAL for _, cmd in fake.manual)
        eng.start_lock(Box(*camera.box))
        with pytest.raises(LockctlError, match="only while not locked"):
            eng.set_tracker("csrt")
        with pytest.raises(LockctlError, match="simulator's oracle: it needs --vehicle sim"):
            eng.set_tracker("truth")  # the oracle needs the simulator
    finally:
        eng.close()
    assert fake.manual[-1][1] == NEUTRAL


def test_writer_error_sends_neutral_and_alerts(fake, camera, tmp_path) -> None:
    eng = make_engine(fake, camera, tmp_path)
    try:
        lock_and_push(eng, fake, camera)
        (tmp_path / "no-disturb-s-kcf.mcap.part").unlink()  # the file vanishes under the writer
        t = time.monotonic()
        wait_until(
            lambda: any(a.startswith("DISK ERROR") for a in eng.snapshot().alerts), 5, "DISK ERROR"
        )
        assert eng.state == "lost" and time.monotonic() - t < 5
        t_alert = time.monotonic()
        wait_until(lambda: only_neutral_after(fake, t_alert + 0.05), 2, "only neutral")
    finally:
        eng.close()
    assert fake.manual[-1][1] == NEUTRAL


def test_no_lock_while_the_link_is_down_or_the_video_stalled(fake, camera, tmp_path) -> None:
    eng = make_engine(fake, camera, tmp_path)
    try:
        camera.paused = True

        def stalled() -> bool:
            return eng._mono() - eng._mailbox.last_arrival_ns > 600_000_000

        wait_until(
            lambda: "VIDEO STALLED" in eng.snapshot().alerts or stalled(), 3, "stalled video"
        )
        with pytest.raises(LockctlError, match="video has stalled"):
            eng.start_lock(Box(*camera.box))
        camera.paused = False
        fake.mute = True
        wait_until(lambda: not eng.link.link_ok(), 4, "link down")
        with pytest.raises(LockctlError, match="link is down"):
            eng.start_lock(Box(*camera.box))
        assert eng.state == "idle" and list(tmp_path.iterdir()) == []
    finally:
        eng.close()
    assert all(cmd == NEUTRAL for _, cmd in fake.manual)


def test_an_error_inside_a_step_gives_neutral_and_the_loop_survives(fake, camera, tmp_path) -> None:
    from tests.support.engine_fakes import FakeCamera

    eng = make_engine(fake, camera, tmp_path)
    bigger = None
    try:
        lock_and_push(eng, fake, camera)
        camera.close()  # the camera restarts at another size: the tracker refuses its frames
        bigger = FakeCamera(camera.port, size=(480, 360)).start()
        wait_until(
            lambda: any(a.startswith("ENGINE ERROR") for a in eng.snapshot().alerts),
            5,
            "ENGINE ERROR",
        )
        t = time.monotonic()
        assert eng.state == "lost"
        wait_until(lambda: only_neutral_after(fake, t + 0.05), 2, "only neutral")
        eng.start_lock(Box(*bigger.box))  # the loop is alive: a new lock works
        bigger.offset = (10, 0)
        wait_until(lambda: thrusting(fake), 5, "thrust after relock")
        assert not any(a.startswith("ENGINE ERROR") for a in eng.snapshot().alerts)
    finally:
        eng.close()
        if bigger is not None:
            bigger.close()
    assert fake.manual[-1][1] == NEUTRAL


def test_estop_during_a_slow_lock_start_wins(fake, camera, tmp_path) -> None:
    """Boosting trains ~1 s at init: an e-stop pressed meanwhile must not be undone by it."""
    import threading

    eng = make_engine(fake, camera, tmp_path)
    in_init, release = threading.Event(), threading.Event()
    real_lock = eng.core.lock

    def slow_lock(*args, **kw):
        in_init.set()
        release.wait(5)
        return real_lock(*args, **kw)

    eng.core.lock = slow_lock  # type: ignore[method-assign]
    errors: list[Exception] = []

    def locker() -> None:
        try:
            eng.start_lock(Box(*camera.box))
        except LockctlError as exc:
            errors.append(exc)

    try:
        eng.arm()
        t = threading.Thread(target=locker)
        t.start()
        assert in_init.wait(5)
        threading.Timer(1.3, release.set).start()  # init ends after estop gave up the lock (1 s)
        eng.estop()
        t.join(5)
        assert errors and "e-stop" in str(errors[0])
        assert eng.state == "stopped" and not fake.armed
        camera.offset = (12, 0)
        n = len(fake.manual)
        wait_until(lambda: len(fake.manual) > n + 10, 3, "more commands")
        assert all(cmd == NEUTRAL for _, cmd in fake.manual)
    finally:
        release.set()
        eng.close()


def test_a_frame_taken_before_the_lock_is_not_stepped(fake, camera, tmp_path) -> None:
    """The control loop can take a frame from the mailbox just before a lock on that very
    frame gets the core lock (a CI failure: a replay of the recording matched 0 % of the
    live boxes). The tracker must not be updated on its own init frame: the first track
    record is for a later frame, as replay's lock segment assumes."""
    import threading

    eng = make_engine(fake, camera, tmp_path)
    real_lock, mailbox = eng.core.lock, eng._mailbox
    real_post, real_take = mailbox.post, mailbox.take
    post_lock, gate_open = threading.Lock(), threading.Event()
    gate_open.set()
    handed_back: list[object] = []
    taken_back = threading.Event()

    def gated_post(vf) -> None:  # the video pump's: held while the init frame waits
        deadline, held = time.monotonic() + 5, False
        while time.monotonic() < deadline:
            with post_lock:
                if gate_open.is_set():
                    # a frame this harness held back arrives now (else: a video stall)
                    real_post(vf._replace(arrival_ns=eng._mono()) if held else vf)
                    return
            held = True
            gate_open.wait(0.05)
        real_post(vf)

    through_harness = threading.Event()

    def recorded_take(timeout_s: float):
        through_harness.set()
        vf = real_take(timeout_s)
        if vf is not None and any(vf is f for f in handed_back):
            taken_back.set()
            gate_open.set()
        return vf

    def lock_then_hand_back(frame, *args, **kw):
        out = real_lock(frame, *args, **kw)
        # as if the loop had taken the init frame a moment before the lock; arrived now
        # for the watchdog, which would otherwise count the tracker's init as a stall
        again = frame._replace(arrival_ns=eng._mono())
        with post_lock:
            gate_open.clear()
            handed_back.append(again)
            real_post(again)
        return out

    real_step, stepped = eng.core.step, list[int]()

    def counted_step(frame, *args, **kw):
        stepped.append(frame.seq)
        return real_step(frame, *args, **kw)

    mailbox.post, mailbox.take = gated_post, recorded_take  # type: ignore[method-assign]
    eng.core.lock = lock_then_hand_back  # type: ignore[method-assign]
    eng.core.step = counted_step  # type: ignore[method-assign]
    try:
        # a take the loop entered before the harness was installed returns to the loop
        # unseen: the init frame handed back into it would never count as taken (a CI
        # failure, the loop starved on its way into that take); lock once it is through
        wait_until(through_harness.is_set, 3, "the loop to take through the harness")
        eng.start_lock(Box(*camera.box))
        wait_until(taken_back.is_set, 3, "the loop to take the init frame")
        wait_until(lambda: len(stepped) >= 10, 8, "10 tracker steps")
        eng.stop_lock()
    finally:
        gate_open.set()
        eng.close()
    with open_recording(tmp_path / "no-disturb-s-kcf.mcap") as rec:
        records = list(rec.records(["/lock/track", "/lock/event"]))
    start = next(r for r in records if isinstance(r, EventRecord) and r.kind == "lock_start")
    tracks = [r.frame_seq for r in records if isinstance(r, TrackRecord)]
    kinds = [(r.kind, r.frame_seq) for r in records if isinstance(r, EventRecord)]
    assert tracks and min(tracks) > start.frame_seq, (start.frame_seq, tracks[:3], kinds)


def test_the_writer_is_prepared_when_the_engine_starts(fake, camera, tmp_path, monkeypatch) -> None:
    """The typestore and the metadata validator are built at start, not by the first lock
    (which holds the core lock while it opens its file: ~0.7 s of no steps)."""
    import lockctl.engine.runtime as runtime

    calls: list[int] = []
    real = runtime.prepare_recordings
    monkeypatch.setattr(runtime, "prepare_recordings", lambda: (calls.append(1), real())[1])
    eng = make_engine(fake, camera, tmp_path)
    try:
        assert calls == [1] and eng.state == "idle"
    finally:
        eng.close()
