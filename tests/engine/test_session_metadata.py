"""One session-metadata builder: a live recording (the real Engine against the fake
ArduSub and camera) and a bench recording (the closed loop in virtual time) both validate
against session.schema.json with the same keys, and their safety timings are the values
of the constants and objects that enforce them."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from lockctl.core.lock_core import MAX_DT_S
from lockctl.engine import STALL_NS, Engine, EngineConfig
from lockctl.geometry import Box
from recorder.read.reader import open_recording
from recorder.typestore import validate_metadata
from replay.bench.closed_loop import RunSpec, run_closed_loop
from tests.support.wait import wait_until

#: sections whose keys are the builder's (the others are free-form: software, params, ...)
FIXED = ("acquisition", "object", "disturbance", "tracker", "gains", "control", "vehicle", "video")


def live_metadata(fake, camera, tmp_path: Path) -> tuple[dict[str, Any], Engine]:
    eng = Engine(
        EngineConfig(vehicle=fake.url, video=camera.url, out_dir=tmp_path / "live", tracker="kcf")
    )
    (tmp_path / "live").mkdir()
    eng.start(link_timeout_s=3)
    try:
        wait_until(lambda: eng.latest_frame() is not None, 5, "a decoded frame")
        eng.start_lock(Box(*camera.box))
        eng.stop_lock()
        assert eng.recording is not None and eng.recording.final is not None
        with open_recording(eng.recording.final) as rec:
            return rec.metadata, eng
    finally:
        eng.close()


def bench_metadata(tmp_path: Path) -> dict[str, Any]:
    spec = RunSpec(
        tracker="kcf",
        object="s",
        disturbance="no",
        seed=3,
        duration_s=1.0,
        out_dir=str(tmp_path),
        cost_ms=3.8,
    )
    run_closed_loop(spec)
    with open_recording(spec.path) as rec:
        return rec.metadata


def test_live_and_bench_metadata_have_the_same_keys(fake, camera, tmp_path) -> None:
    live, eng = live_metadata(fake, camera, tmp_path)
    bench = bench_metadata(tmp_path)
    for meta in (live, bench):
        validate_metadata(meta)
    assert set(live) == set(bench)
    for section in FIXED:
        if section == "video":  # beside the builder's keys, the source's own receive details
            source = eng.source
            receive = set(source.metadata()) if hasattr(source, "metadata") else set()
            assert set(live[section]) - receive == set(bench[section]), section
            continue
        assert set(live[section]) == set(bench[section]), section
    assert set(live["gains"]["x"]) == set(bench["gains"]["x"]) == {"kp", "ki"}
    # what differs is the values, each where the session kind has one
    assert live["bench"] is None and bench["bench"]["cost_ms"] == 3.8
    assert live["video"]["fps"] is None and bench["video"]["fps"] == 30.0
    assert live["video"]["jpeg_quality"] is None and bench["video"]["jpeg_quality"] == 90
    assert live["vehicle"]["mode"] == "MANUAL" and bench["vehicle"]["mode"] == "ALT_HOLD"
    assert live["tracker"]["factory"] == bench["tracker"]["factory"]
    assert live["tracker"]["factory"].endswith("TrackerKCF_create")
    # the safety timings come from what enforces them
    link = eng.link
    assert link is not None
    assert live["control"]["max_dt_s"] == bench["control"]["max_dt_s"] == MAX_DT_S
    assert live["control"]["video_stall_s"] == STALL_NS / 1e9
    assert live["control"]["manual_control_hz"] == link.manual_hz
    assert live["control"]["command_ttl_s"] == link.command_ttl_ns / 1e9
    assert live["control"]["link_lost_s"] == link.lost_after_ns / 1e9
    assert bench["control"]["manual_control_hz"] == bench["video"]["fps"]  # every frame
    assert bench["control"]["link_lost_s"] is None  # no link in virtual time
