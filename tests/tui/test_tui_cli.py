"""`rovlock live` argument handling: bad input is one line and exit 2, before any UI."""

from __future__ import annotations

from pathlib import Path

import pytest

from lockctl.cli.main import main


def test_live_is_registered_with_an_example(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        main(["live", "--help"])
    assert exc.value.code == 0
    out = capsys.readouterr().out
    assert "example:\n  rovlock live" in out
    for option in ("--vehicle", "--video", "--out", "--gains"):
        assert option in out


def test_missing_gains_file_is_one_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    code = main(["live", "--out", str(tmp_path), "--gains", str(tmp_path / "nope.json")])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and "nope.json" in err
    assert "Traceback" not in err


def test_bad_gains_are_refused(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    gains = tmp_path / "g.json"
    gains.write_text('{"x": {"kp": 1, "ki": 0}}')
    assert main(["live", "--out", str(tmp_path), "--gains", str(gains)]) == 2
    assert "axes x, y, z, r" in capsys.readouterr().err


def test_unknown_tracker_is_refused_before_anything_starts(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["live", "--out", str(tmp_path), "--tracker", "yolo"]) == 2
    err = capsys.readouterr().err
    assert "yolo" in err and err.count("\n") == 1


def test_truth_needs_the_simulator(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    args = ["live", "--out", str(tmp_path), "--vehicle", "udpin:127.0.0.1:0", "--tracker", "truth"]
    assert main(args) == 2
    assert "truth" in capsys.readouterr().err


def test_out_folder_that_is_a_file(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("x")
    assert main(["live", "--out", str(blocker / "sub")]) == 2
    assert "cannot create the recording folder" in capsys.readouterr().err  # as lock says


SESSION = [
    "--tracker",
    "kcf",
    "--tracker-param",
    "detect_thresh=0.4",
    "--object",
    "l",
    "--disturbance",
    "with",
    "--seed",
    "3",
    "--work-size",
    "320x240",
]


def test_live_and_lock_make_the_same_session_from_the_same_options(tmp_path: Path) -> None:
    """The session options are declared once (lockctl/cli/session_options.py): the same argv
    gives `rovlock live` and `rovlock lock` the same EngineConfig."""
    from lockctl.cli.live import build_config
    from lockctl.cli.lock import _config
    from lockctl.cli.main import build_parser

    argv = [*SESSION, "--out", str(tmp_path / "rec")]
    live = build_config(build_parser().parse_args(["live", *argv]))
    lock, box = _config(build_parser().parse_args(["lock", *argv]), sim=True)
    assert live == lock and box is None
    assert (live.tracker, live.object, live.disturbance, live.seed) == ("kcf", "l", "with", 3)
    assert live.work_size == (320, 240) and live.tracker_params == {"detect_thresh": 0.4}
    assert (tmp_path / "rec").is_dir()


@pytest.mark.parametrize("command", ["live", "lock"])
@pytest.mark.parametrize(
    ("option", "value", "said"),
    [("--disturbance", "storm", "storm"), ("--object", "Big Rock", "Big Rock")],
)
def test_a_bad_experiment_name_is_one_line_in_both_commands(
    command: str,
    option: str,
    value: str,
    said: str,
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
) -> None:
    assert main([command, "--out", str(tmp_path / "rec"), option, value]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"rovlock {command}: error: ") and said in err, err
    assert err.count("\n") == 1 and not (tmp_path / "rec").exists()
