"""Replaying recorded sessions: fidelity, paces, failures, H.264, truncated files."""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

import lockctl.trackers.opencv as trackers
from recorder.read.reader import open_recording
from replay.criterion import FailCriterion
from replay.errors import ReplayError
from replay.runner import Job, run_job

BOX = ["x", "y", "w", "h"]
LIVE = ["live_x", "live_y", "live_w", "live_h"]


def _live_tracks(path: Path) -> dict[int, tuple[float, ...]]:
    with open_recording(path) as rec:
        return {r.frame_seq: r.raw_box for r in rec.records(["/lock/track"])}


@pytest.mark.parametrize("tracker", trackers.TRACKER_NAMES)
def test_recorded_tracker_at_recorded_pace_is_bit_identical(
    recording: Callable[..., Path], tracker: str
) -> None:
    path = recording(tracker)
    live = _live_tracks(path)
    res = run_job(Job(str(path), "recorded", "recorded"))
    row, df = res.row, res.frames
    assert row["tracker"] == row["recorded_tracker"] == tracker
    proc = df[df["processed"]]
    assert sorted(proc["frame_seq"]) == sorted(live)  # the frames the live tracker saw
    assert (~df["processed"]).sum() > 0  # and the live run skipped some
    assert row["fidelity"] == 100.0
    assert row["fidelity_frames"] == len(live)
    got = {int(s): tuple(b) for s, b in zip(proc["frame_seq"], proc[BOX].to_numpy(), strict=True)}
    assert got == live
    assert not row["fail"]


def test_another_tracker_gives_a_sensible_report(recording: Callable[..., Path]) -> None:
    path = recording("csrt")
    row = run_job(Job(str(path), "kcf", "recorded")).row
    assert (row["tracker"], row["recorded_tracker"]) == ("kcf", "csrt")
    assert row["fidelity"] < 100.0 and row["fidelity_frames"] == row["processed"]
    assert not row["fail"]
    assert row["reference"] == "truth"
    # the target drifts +-14 px by +-8 px around the reference: a tracker that holds it
    assert 0.0 < row["median_position_error_px"] < 20.0
    assert row["success_auc"] > 0.5 and row["precision_20px"] > 0.9
    assert 0.0 < row["median_yaw_error_rad"] < 0.1
    assert row["fps"] > 0 and math.isfinite(row["update_ms_median"])


def test_paces_every_and_recorded(recording: Callable[..., Path]) -> None:
    path = recording("csrt")
    every = run_job(Job(str(path), "mosse", "every"))
    rec = run_job(Job(str(path), "mosse", "recorded"))
    live = _live_tracks(path)
    assert every.row["processed"] == every.row["frames"] == len(every.frames)
    assert rec.row["processed"] == len(live) < rec.row["frames"]
    # frames the tracker skipped hold the last box and are not counted at these paces
    skipped = rec.frames[~rec.frames["processed"]]
    assert not skipped["counted"].any() and skipped["x"].notna().all()


def test_realtime_pace_skips_as_the_measured_speed_allows(recording: Callable[..., Path]) -> None:
    path = recording("csrt")
    clock = iter(range(0, 10**12, 50_000_000))  # each update takes 50 ms
    res = run_job(Job(str(path), "kcf", "realtime"), perf=lambda: next(clock))
    df = res.frames
    n = len(df)
    # a 20 fps tracker on a 30 fps camera keeps up with two frames of three
    assert abs(res.row["processed"] - n * 2 / 3) <= 2
    assert df["counted"].all()  # VOT realtime: skipped frames count with the held box
    stamps = df.loc[df["processed"], "stamp_ns"].to_numpy()
    assert (np.diff(stamps) <= 67_000_000).all()  # never fell behind more than one frame
    assert res.row["update_ms_median"] == pytest.approx(50.0)


def test_recorded_failure_is_marked_fail(recording: Callable[..., Path]) -> None:
    path = recording("kcf", scenario="fail", disturbance="with")
    with open_recording(path) as rec:
        lost = [r for r in rec.records(["/lock/event"]) if r.kind == "track_lost"]
    assert lost, "the live tracker lost the target at the cut"
    row = run_job(Job(str(path), "recorded", "recorded")).row
    assert row["fail"] and row["fidelity"] == 100.0
    assert row["first_failed_frame"] == lost[0].frame_seq
    assert row["fail_reason"] in lost[0].detail


def test_reinit_counts_failures(recording: Callable[..., Path]) -> None:
    path = recording("kcf", scenario="fail", disturbance="with")
    crit = FailCriterion(reinit=True, reinit_skip=5)
    res = run_job(Job(str(path), "kcf", "every", crit))
    row, df = res.row, res.frames
    assert row["fail"] and row["failures"] >= 1 and row["reinit"]
    assert df["reinit"].sum() >= 1
    first = row["first_failed_frame"]
    again = int(df.loc[df["reinit"], "frame_seq"].iloc[0])
    assert again == first + 5  # re-initialised reinit_skip frames after the failure
    after = df[df["frame_seq"] > again]
    # on the true box, far from the operator's box, it tracks on (no spurious "jump")
    assert after["processed"].all() and after["ok"].all() and row["failures"] == 1
    assert row["failures_per_100"] == pytest.approx(100.0 * row["failures"] / row["processed"])


def test_mosse_is_probed_at_a_lock_it_was_not_recorded_with_and_at_each_reinit(
    recording: Callable[..., Path],
) -> None:
    """MOSSE fails its very first update on the scene's 64x52 box (a size it cannot hold:
    lockctl.core.tracking.probe_box).  Live probes sizes near it at the lock; replay
    probes the same way when MOSSE replays another tracker's recording and when it is
    re-initialised on the true box, so no stop comes from a box the truth shows held
    (issue 24: MOSSE's two false stops at IoU 1.00, open loop)."""
    from lockctl.core.tracking import TrackerRun
    from tests.support.make_recording import Scene

    scene = Scene(3, 40)
    unprobed = TrackerRun.start("mosse", scene.render(0), scene.box(0))
    assert not unprobed.update(scene.render(1)).tracker_ok  # what would have stopped it

    # the lock on another tracker's recording: probed, it starts and holds (this ROI
    # happens to hold unprobed too, so the half that fails without the probe is the re-init
    # below; the lock's own case is docs/bench.md's open-loop measurement, 2 -> 0 stops)
    lock = run_job(Job(str(recording("csrt")), "mosse", "every", FailCriterion(reinit=True)))
    assert lock.row["failures"] == 0 and lock.frames["ok"].all()
    assert lock.row["stops"] == 0 and lock.row["ao"] > 0.7

    # the cut moves the target away: one right stop, then a re-init on the true box
    cut = recording("kcf", scenario="fail", disturbance="with")
    res = run_job(Job(str(cut), "mosse", "every", FailCriterion(reinit=True, reinit_skip=5)))
    df = res.frames
    assert res.row["failures"] == 1 and df["reinit"].sum() == 1
    again = int(df.loc[df["reinit"], "frame_seq"].iloc[0])
    after = df[df["frame_seq"] > again]
    assert after["processed"].all() and after["ok"].all()
    assert (after["iou_truth"] > 0.5).all()


def test_truth_oracle_and_h264(recording: Callable[..., Path]) -> None:
    path = recording("csrt")
    truth = run_job(Job(str(path), "truth", "every")).row
    assert truth["success_auc"] == pytest.approx(20 / 21)  # IoU 1 with the true box
    h264 = recording("kcf", fmt="h264")
    row = run_job(Job(str(h264), "recorded", "recorded")).row
    assert row["fidelity"] == 100.0 and row["processed"] > 0


def test_truncated_recording_replays_what_it_can(
    recording: Callable[..., Path], tmp_path: Path
) -> None:
    src = recording("mosse")
    part = tmp_path / "no-disturb-s-mosse.mcap.part"
    data = src.read_bytes()
    part.write_bytes(data[: len(data) * 2 // 3])
    full = run_job(Job(str(src), "recorded", "recorded")).row
    row = run_job(Job(str(part), "recorded", "recorded")).row
    assert row["truncated"] and "truncated" in row["note"]
    assert 0 < row["frames"] < full["frames"]
    assert row["fidelity"] == 100.0


def test_bad_inputs_are_one_line_errors(recording: Callable[..., Path], tmp_path: Path) -> None:
    bad = tmp_path / "garbage.mcap"
    bad.write_bytes(b"not an mcap file at all")
    with pytest.raises(ReplayError, match="not an MCAP file"):
        run_job(Job(str(bad), "csrt"))
    with pytest.raises(ReplayError, match="unknown tracker"):
        run_job(Job(str(recording("mosse")), "nope"))
    with pytest.raises(ReplayError, match="unknown pace"):
        run_job(Job(str(recording("mosse")), "mosse", "sometimes"))
    with pytest.raises(ReplayError, match="truth"):  # the oracle needs /sim/truth
        run_job(Job(str(recording("mosse", truth=False)), "truth"))


def test_closed_loop_simulator_session(tmp_path: Path) -> None:
    from tests.support.make_recording import make_sim_recording

    path = make_sim_recording(tmp_path, "kcf")
    own = run_job(Job(str(path), "recorded", "recorded")).row
    assert own["fidelity"] == 100.0 and own["fidelity_frames"] == own["processed"] > 20
    other = run_job(Job(str(path), "mosse", "every")).row
    assert other["reference"] == "truth" and other["processed"] == other["frames"]
    assert not other["fail"] and other["success_auc"] > 0.5


def test_recording_without_a_lock_and_with_a_dropped_init_frame(tmp_path: Path) -> None:
    from tests.support.make_recording import make_jpeg_session

    plain = make_jpeg_session(tmp_path / "no-disturb-s-csrt.mcap", lock_at=None)
    row = run_job(Job(str(plain), "recorded", "recorded")).row
    assert row["segments"] == 0 and row["frames"] == 0 and not row["fail"]
    assert "no lock_start" in row["note"]
    dropped = make_jpeg_session(tmp_path / "no-disturb-s-kcf.mcap", lock_at=3, drop={3})
    res = run_job(Job(str(dropped), "kcf", "every"))
    assert "init frame 3 missing, started on frame 4" in res.row["note"]
    assert res.frames["frame_seq"].min() == 5 and res.row["processed"] > 0


def test_find_recordings_in_folders(tmp_path: Path) -> None:
    from replay.source import find_recordings

    (tmp_path / "a.mcap").write_bytes(b"x")
    (tmp_path / "a.mcap.part").write_bytes(b"x")  # recovered already: left out
    (tmp_path / "b.mcap.part").write_bytes(b"x")  # a crash not yet recovered: replayed
    (tmp_path / "notes.txt").write_text("x")
    files, notes = find_recordings([tmp_path, tmp_path / "a.mcap"])
    assert [f.name for f in files] == ["a.mcap", "b.mcap.part"]  # and no duplicate
    assert notes == ["a.mcap.part left out: a.mcap exists beside it"]
    with pytest.raises(ReplayError, match="no such file"):
        find_recordings([tmp_path / "missing"])
