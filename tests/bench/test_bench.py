"""`rovlock bench`: a tiny closed-loop bench twice gives the same table; recordings are a
dataset that replays; the cost model takes frames from slow trackers; bad input."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from lockctl.cli.main import main
from tests.support.bench_argv import one_run

TINY = [
    "--trackers",
    "mosse,truth",
    "--objects",
    "s",
    "--disturbances",
    "with",
    "--duration",
    "1.5",
]


@pytest.fixture(scope="module")
def two_runs(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    a = tmp_path_factory.mktemp("bench") / "a"
    b = tmp_path_factory.mktemp("bench") / "b"
    assert main(["bench", *TINY, "--out", str(a), "--jobs", "1"]) == 0
    assert main(["bench", *TINY, "--out", str(b), "--jobs", "2"]) == 0
    return a, b


def test_tiny_bench_twice(two_runs: tuple[Path, Path], tmp_path: Path) -> None:
    """One test (not three) so that pytest-xdist does not run the two benches per worker."""
    a, b = two_runs
    table = (a / "table.md").read_text()
    assert table == (b / "table.md").read_text()
    assert (a / "table.tex").read_text() == (b / "table.tex").read_text()
    assert (a / "summary.csv").read_text() == (b / "summary.csv").read_text()
    # the recordings too, byte for byte: /lock/track's update_ns is the charged cost
    recs = sorted(p.name for p in a.glob("*.mcap"))
    assert recs == sorted(p.name for p in b.glob("*.mcap")) and len(recs) == 2
    differ = [n for n in recs if (a / n).read_bytes() != (b / n).read_bytes()]
    assert not differ, f"--jobs 1 and --jobs 2 recorded other bytes: {differ}"
    assert "| with-disturb-s |" in table and "What only the simulator knows" in table
    for name in ("mosse", "truth"):
        assert name in table.splitlines()[4]
    # wall-clock figures live apart, one entry per run
    wall = json.loads((a / "wall.json").read_text())
    assert len(wall["runs"]) == 2 and all(r["wall_s"] > 0 for r in wall["runs"])
    rows = json.loads((a / "summary.json").read_text())
    assert all(r["wall_s"] is None and r["fps"] is None for r in rows)
    _recordings_are_a_dataset_that_replays(a, tmp_path)
    _the_oracle_holds_the_vehicle(a)


def _recordings_are_a_dataset_that_replays(a: Path, tmp_path: Path) -> None:
    from recorder.read.reader import open_recording
    from replay.dataset.index import check_dataset

    files = sorted(p.name for p in a.glob("*.mcap"))
    assert files == ["with-disturb-s-mosse.mcap", "with-disturb-s-truth.mcap"]
    problems, count = check_dataset(a)
    assert count == 2 and problems == []
    with open_recording(a / "with-disturb-s-mosse.mcap") as rec:
        assert rec.metadata["acquisition"]["tracker"] == "mosse"
        assert rec.metadata["bench"]["cost_ms"] == pytest.approx(0.6)
        topics = rec.topics
        assert topics["/camera/image/compressed"][1] == 45 - 15  # frames from the lock on
        assert topics["/sim/truth"][1] == 30 and topics["/lock/track"][1] >= 25
    out = tmp_path / "replayed"
    assert (
        main(
            [
                "replay",
                str(a / "with-disturb-s-mosse.mcap"),
                "--trackers",
                "recorded",
                "--pace",
                "recorded",
                "--jobs",
                "1",
                "--out",
                str(out),
            ]
        )
        == 0
    )
    rows = json.loads((out / "summary.json").read_text())
    assert rows[0]["fidelity"] == 100.0 and rows[0]["fidelity_frames"] >= 25


def _the_oracle_holds_the_vehicle(a: Path) -> None:
    rows = {r["tracker"]: r for r in json.loads((a / "summary.json").read_text())}
    truth = rows["truth"]
    assert truth["fail"] is False and truth["processed"] >= 25
    assert truth["true_position_error_m"] < 0.05
    assert truth["processed_fps"] == pytest.approx(30.0)  # every frame after the lock


def test_a_slow_tracker_processes_fewer_frames(tmp_path: Path) -> None:
    costs = tmp_path / "costs.json"
    costs.write_text(json.dumps({"costs_ms": {"mosse": 99.0}, "overhead_ms": 1.0}))
    out = tmp_path / "slow"
    assert main(one_run(out, duration=1.5, extra=("--costs", str(costs)))) == 0
    row = json.loads((out / "summary.json").read_text())[0]
    # lock at frame 15 (0.5 s); the first update starts at frame 16, then one every
    # 100 ms of virtual time until 1.5 s: ceil((1.5 - 16/30) / 0.1) = 10 updates
    assert row["processed"] == 10
    assert json.loads((out / "costs.json").read_text())["costs_ms"] == {"mosse": 99.0}
    from recorder.read.reader import open_recording

    with open_recording(out / "no-disturb-s-mosse.mcap") as rec:
        charged = [r.update_ns for r in rec.records(["/lock/track"])]
    assert charged == [99_000_000] * 10  # each update recorded as the cost it was charged


def test_bad_input(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["bench", "--trackers", "goturn", "--out", str(tmp_path / "x")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "unknown tracker goturn" in err[0]
    assert main(["bench", "--seeds", "a", "--out", str(tmp_path / "x")]) == 2
    assert main(["bench", "--costs", str(tmp_path / "none.json"), "--out", str(tmp_path)]) == 2
    assert not (tmp_path / "x").exists()
    taken = tmp_path / "taken"
    taken.mkdir()
    (taken / "no-disturb-s-mosse.mcap").write_bytes(b"precious")
    capsys.readouterr()
    assert main(one_run(taken)) == 2
    assert "never overwritten" in capsys.readouterr().err
    assert (taken / "no-disturb-s-mosse.mcap").read_bytes() == b"precious"


@pytest.mark.parametrize(
    ("options", "says"),
    [
        (["--jobs", "0"], "--jobs must be at least 1, got 0"),
        (["--scheduler", "tcp://127.0.0.1:1"], "--scheduler needs --engine dask"),
    ],
)
def test_parallel_options_are_checked_like_replays(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], options: list[str], says: str
) -> None:
    """bench and replay share --jobs/--engine/--scheduler and their checks (replay/cli.py)."""
    for command in ("bench", "replay"):
        out = str(tmp_path / command)
        extra = [str(tmp_path)] if command == "replay" else []  # not read: options first
        assert main([command, *extra, *options, "--out", out]) == 2
        (line,) = capsys.readouterr().err.strip().splitlines()
        assert line == f"rovlock {command}: error: {says}"
        assert not (tmp_path / command).exists()


def test_measured_costs_are_saved_in_the_costs_format(tmp_path: Path) -> None:
    from replay.bench.report import load_costs, measure_costs
    from replay.errors import ReplayError

    costs = measure_costs(["mosse", "kcf", "truth"], n_frames=6)
    assert set(costs["costs_ms"]) == {"mosse", "kcf", "truth"}
    assert costs["costs_ms"]["truth"] == 0.0
    assert 0 < costs["costs_ms"]["mosse"] < 1000 and 0 < costs["costs_ms"]["kcf"] < 1000
    assert "measured on" in costs["source"]
    path = tmp_path / "costs.json"
    path.write_text(json.dumps(costs))
    assert load_costs(path)["costs_ms"] == costs["costs_ms"]
    path.write_text(json.dumps({"costs_ms": {"mosse": -1}}))
    with pytest.raises(ReplayError, match="milliseconds >= 0"):
        load_costs(path)


def test_repeats_write_intervals_comparisons_and_ranking(tmp_path: Path) -> None:
    import pandas as pd

    out = tmp_path / "rep"
    assert main(["bench", *TINY, "--repeats", "3", "--jobs", "2", "--out", str(out)]) == 0
    files = sorted(p.name for p in out.glob("*.mcap"))
    assert files == sorted(
        f"with-disturb-s-{t}{r}.mcap" for t in ("mosse", "truth") for r in ("", "-r2", "-r3")
    )
    stats = pd.read_csv(out / "stats.csv")
    assert stats[["experiment", "tracker"]].values.tolist() == [
        ["with-disturb-s", "mosse"],
        ["with-disturb-s", "truth"],
        ["all", "mosse"],
        ["all", "truth"],
    ]
    assert (stats["runs"] == 3).all()
    for m in ("median_position_error_px", "median_yaw_error_rad", "true_position_error_m"):
        good = stats[stats[f"{m}_n"] > 0]
        assert (good[f"{m}_ci_low"] <= good[m]).all() and (good[m] <= good[f"{m}_ci_high"]).all()
    summary = pd.read_csv(out / "summary.csv")
    assert sorted(summary["seed"]) == [0, 0, 1, 1, 2, 2]
    comp = pd.read_csv(out / "comparisons.csv")
    assert set(comp["metric"]) == {
        "median_position_error_px",
        "median_yaw_error_rad",
        "true_position_error_m",
        "fail",
    }
    assert not comp["significant"].any()  # 3 pairs: p >= 2/8 whatever the figures
    ranking = " ".join((out / "ranking.md").read_text().split())
    assert "Here: 3 repeats: too few for a difference within one experiment" in ranking
    table = (out / "table.md").read_text()
    row = next(ln for ln in table.splitlines() if ln.startswith("| with-disturb-s |"))
    assert row.count("[") >= 2 and "/3 FAIL)" in row  # median [low, high], fails/runs
    assert (out / "plots" / "with-disturb-s-intervals.png").stat().st_size > 0
    assert json.loads((out / "replay.json").read_text())["seeds"] == "0,1,2"
    capsys_free = main(
        ["bench", *TINY, "--repeats", "2", "--seeds", "0", "--out", str(tmp_path / "x")]
    )
    assert capsys_free == 2 and not (tmp_path / "x").exists()


def test_severities_write_robustness_csv_and_plot(tmp_path: Path) -> None:
    import pandas as pd

    out = tmp_path / "rob"
    assert (
        main(
            [
                "bench",
                "--trackers",
                "truth",
                "--objects",
                "s",
                "--disturbances",
                "bubble",
                "--duration",
                "2",
                "--severities",
                "0.25,1.0",
                "--out",
                str(out),
            ]
        )
        == 0
    )
    table = pd.read_csv(out / "robustness.csv")
    assert list(table["severity"]) == [0.25, 1.0]
    assert set(table["experiment"]) == {"bubble-disturb-s"} and set(table["tracker"]) == {"truth"}
    assert {
        "runs",
        "fail_rate",
        "fail_rate_low",
        "fail_rate_high",
        "median_position_error_px",
        "true_yaw_error_rad_high",
    } <= set(table.columns)
    assert (table["runs"] == 1).all() and table["fail_rate"].between(0, 1).all()
    png = (out / "robustness.png").read_bytes()
    assert png.startswith(b"\x89PNG") and len(png) > 5000
    for sev in ("0.25", "1"):
        rec = out / f"severity-{sev}" / "bubble-disturb-s-truth.mcap"
        assert rec.is_file()
        from recorder.read.reader import open_recording

        with open_recording(rec) as r:
            assert r.metadata["simulator"]["severity"] == float(sev)
            assert r.metadata["disturbance"]["severity"] == float(sev)


def test_bad_severities_are_refused(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["bench", "--severities", "0,1", "--out", str(tmp_path / "x")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--severities" in err[0]
    assert not (tmp_path / "x").exists()
