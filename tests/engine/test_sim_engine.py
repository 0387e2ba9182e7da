"""The engine against the real simulator (SimVehicle in its own process, UDP on 127.0.0.1)."""

from __future__ import annotations

import bisect
import json
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from lockctl.core.control import NEUTRAL
from lockctl.engine import Engine, EngineConfig
from recorder.read.reader import open_recording
from recorder.records import MavlinkRecord
from recorder.typestore import validate_metadata
from tests.support.cli import ENV
from tests.support.wait import wait_until

FIELDS = (
    "file",
    "frames",
    "processed",
    "fps",
    "fail",
    "median_position_error_px",
    "median_yaw_error_rad",
    "truth_median_position_error_m",
    "truth_median_yaw_error_rad",
)


HOLD_FRAMES = 180  # 6 s of the simulator's 30 fps camera


def lock_session(tmp: Path, tracker: str, frames: int = HOLD_FRAMES, most_s: float = 60.0) -> dict:
    """`rovlock lock` held until it has recorded ``frames`` frames, then stopped with SIGINT
    (an operator's Ctrl-C).  A count, not a duration: on a loaded machine the simulator
    renders slower than real time and a fixed duration records fewer frames; ``most_s``
    only bounds a session that never gets there (it then ends by itself, status 0)."""
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "lockctl",
            "lock",
            "--tracker",
            tracker,
            "--object",
            "s",
            "--disturbance",
            "no",
            "--duration",
            str(most_s),
            "--out",
            str(tmp),
            "--json",
            "--status-every",
            "0.25",  # status lines on stderr with --json: rec=NNNf/...
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=ENV,
    )
    try:
        assert proc.stderr is not None
        for line in proc.stderr:
            if (m := re.search(r" rec=(\d+)f/", line)) and int(m.group(1)) >= frames:
                proc.send_signal(signal.SIGINT)
                break
        out, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()  # only on a timeout: ours, by its id
            proc.wait(5)
    assert proc.returncode == 128 + signal.SIGINT, err
    res = json.loads(out)
    assert res["stopped_by"] == "SIGINT", res
    return res


@pytest.mark.parametrize("tracker", ["mosse", "truth"])
def test_a_locked_session_on_the_structure_stays_put(tmp_path: Path, tracker: str) -> None:
    """A real OpenCV tracker and the oracle close the loop live.  The real one is MOSSE,
    the cheapest: this bounds the engine, not the machine.  With CSRT (a ~40 ms update,
    more on a slow core) the bound measured the load: beside the rest of the suite on a
    2-core 2.0 GHz machine CSRT processed 2.5 fps and drifted 0.43 m (KCF 10.9 fps,
    0.054 m; MOSSE 21.7 fps, 0.044 m; one run each, session 6); the slow trackers' delay
    is measured where it is charged, in rovlock bench (docs/bench.md)."""
    out = lock_session(tmp_path, tracker)
    assert set(FIELDS) <= set(out) and not out["fail"], out
    assert Path(out["file"]).name == f"no-disturb-s-{tracker}.mcap"
    assert out["frames"] > 100 and out["processed"] > 20, out
    # measured beside the suite on a 2-core machine: MOSSE 0.044 m, the oracle 0.005 m
    limit = {"mosse": 0.15, "truth": 0.03}[tracker]
    assert out["truth_median_position_error_m"] < limit, out
    assert out["truth_median_yaw_error_rad"] < 0.05, out
    with open_recording(out["file"]) as rec:
        meta = rec.metadata
        assert meta["simulator"]["seed"] == 0 and meta["vehicle"]["url"] == "sim"
        params = meta["vehicle"]["params"]
        assert params["FS_PILOT_TIMEOUT"] > 0 and "JS_GAIN" in params
        # the preflight checklist it was recorded under: the simulator's 3 s timeout warns
        pre = {c["name"]: c for c in meta["vehicle"]["preflight"]["checks"]}
        assert pre["FS_PILOT_TIMEOUT"]["status"] == "warn" and pre["mode"]["value"] == "ALT_HOLD"
        assert meta["vehicle"]["preflight"]["status"] == out["preflight"]["status"] == "warn"
        validate_metadata(meta)
        assert rec.topics["/sim/truth"][1] == out["frames"]


def _manual(rec: MavlinkRecord) -> tuple[int, int, int, int] | None:
    if not rec.outgoing or rec.msgname != "MANUAL_CONTROL":
        return None
    msg = mavlink2.MAVLink(None).decode(bytearray(rec.data))
    return (msg.x, msg.y, msg.z, msg.r)


def test_killing_the_simulators_mavlink_gives_link_lost_and_only_neutral(tmp_path: Path) -> None:
    eng = Engine(EngineConfig(vehicle="sim", out_dir=tmp_path, tracker="truth", disturbance="with"))
    eng.start()
    try:
        eng.set_mode("MANUAL")
        eng.arm()
        wait_until(lambda: eng.truth_box() is not None and eng.latest_frame(), 15, "the target")
        eng.start_lock(eng.truth_box())
        wait_until(lambda: eng.snapshot().command != NEUTRAL, 15, "thrust")
        eng.sim.call("mavlink.stop")
        t_kill = time.time_ns()
        wait_until(lambda: "LINK LOST" in eng.snapshot().alerts, 4, "LINK LOST")
        assert eng.state == "lost"
        wait_until(lambda: time.time_ns() > t_kill + 3_000_000_000, 5, "3 s")
    finally:
        eng.close()
    with open_recording(eng.recording.final) as rec:
        sent = [
            (r.stamp_ns, _manual(r))
            for r in rec.records(["/vehicle/mavlink"])
            if isinstance(r, MavlinkRecord) and _manual(r) is not None
        ]
    before = [c for t, c in sent if t < t_kill]
    after = [c for t, c in sent if t > t_kill + 2_500_000_000]
    assert any(c != tuple(NEUTRAL) for c in before)
    assert after and all(c == tuple(NEUTRAL) for c in after)


def test_with_the_disturbance_the_oracle_brings_the_vehicle_back_after_each_push(
    tmp_path: Path,
) -> None:
    """The paper's protocol (yaw then surge pushes here, to keep the test short), MANUAL mode so
    that all four axes are ours: after each push the true error falls back to a third of its
    peak within the pause."""
    res = subprocess.run(
        [
            sys.executable,
            "-m",
            "lockctl",
            "lock",
            "--tracker",
            "truth",
            "--disturbance",
            "with",
            "--mode",
            "MANUAL",
            "--duration",
            "21",
            "--out",
            str(tmp_path),
            "--json",
            "--status-every",
            "0",
        ],
        capture_output=True,
        text=True,
        timeout=120,
        env=ENV,
    )
    assert res.returncode == 0, res.stderr
    out = json.loads(res.stdout)
    with open_recording(out["file"]) as rec:
        truth = list(rec.records(["/sim/truth"]))
        events = [(e.kind, e.detail) for e in rec.records(["/lock/event"])]
    assert not out["fail"] and [k for k, _ in events].count("lock_start") == 1, (out, events)
    assert not {"link_lost", "video_stalled"} & {k for k, _ in events}, events
    import math

    from lockctl.core.deviation import wrap_pi

    home = truth[0]

    def err(t) -> tuple[float, float]:
        return math.dist((t.x, t.y, t.z), (home.x, home.y, home.z)), abs(wrap_pi(t.yaw - home.yaw))

    pushes: list[list[int]] = []  # indices of each push phase
    for i, t in enumerate(truth):
        if t.phase and (not pushes or truth[i - 1].phase != t.phase):
            pushes.append([])
        if t.phase:
            pushes[-1].append(i)
    # windows in the frames' own time, not in frame counts: on a loaded machine the camera
    # delivers fewer than 30 frames a second and 90 frames would be more than 3 s
    stamps = [t.stamp_ns for t in truth]

    def until(i: int, seconds: float) -> int:
        """The index just past the frames within ``seconds`` after frame ``i``."""
        return bisect.bisect_right(stamps, stamps[i] + round(seconds * 1e9))

    done = [p for p in pushes if until(p[-1], 3.0) < len(truth)]  # 3 s of pause recorded
    phases = [truth[p[0]].phase for p in done]
    assert {"yaw+", "yaw-", "surge+"} <= set(phases), phases
    for p in done:
        kind = 1 if truth[p[0]].phase.startswith("yaw") else 0
        peak = max(err(truth[i])[kind] for i in range(p[0], until(p[-1], 1.0)))
        after = min(err(truth[i])[kind] for i in range(p[-1] + 1, until(p[-1], 3.0)))
        assert peak > (0.01 if kind else 0.02), (truth[p[0]].phase, peak)  # the push was felt
        assert after < peak / 3, (truth[p[0]].phase, peak, after)
