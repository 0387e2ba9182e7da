"""``rovlock plan init|DIR`` on real folders: one made by ``rovlock bench`` and by live
locks (``rovlock lock`` with the simulator, one of them killed mid-run, leaving its
``.part``); and bad input: one line, exit 2, nothing overwritten."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from lockctl.cli.main import main as rovlock
from recorder.plan import PLAN_FILE

ROVLOCK = [sys.executable, "-m", "lockctl.cli.main"]


def _lock(out: Path, tracker: str, disturbance: str, duration: float) -> subprocess.Popen[str]:
    args = ["lock", "--tracker", tracker, "--disturbance", disturbance, "--out", str(out)]
    return subprocess.Popen(
        [*ROVLOCK, *args, "--duration", str(duration), "--status-every", "0"],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )


def _plan_json(out: Path, capsys: pytest.CaptureFixture[str]) -> dict:
    capsys.readouterr()
    assert rovlock(["plan", str(out), "--json"]) == 0
    return json.loads(capsys.readouterr().out)


def test_plan_of_a_bench_folder_and_live_locks(tmp_path: Path, capsys) -> None:
    out = tmp_path / "pool"
    bench = ["bench", "--trackers", "kcf", "--objects", "s", "--disturbances", "no,with"]
    assert rovlock([*bench, "--duration", "2", "--out", str(out)]) == 0
    assert rovlock(["plan", "init", str(out), "--trackers", "kcf,mosse", "--objects", "s",
                    "--disturbances", "no,with", "--repeats", "2", "--duration", "2",
                    "--operator", "ana"]) == 0  # fmt: skip
    done = _lock(out, "kcf", "no", 2.0)  # a live lock that ends as asked
    assert done.wait(timeout=120) == 0, done.stderr.read() if done.stderr else ""
    killed = _lock(out, "mosse", "with", 60.0)  # a crash: killed while it records
    part = out / "with-disturb-s-mosse.mcap.part"
    deadline = time.monotonic() + 90
    while not part.exists() and time.monotonic() < deadline and killed.poll() is None:
        time.sleep(0.1)
    assert part.exists(), "the lock never started recording"
    time.sleep(1.0)
    os.kill(killed.pid, signal.SIGKILL)
    killed.wait(timeout=30)
    doc = _plan_json(out, capsys)
    cells = {c["cell"]: c for c in doc["cells"]}
    assert list(cells) == [
        "no-disturb-s-kcf",
        "no-disturb-s-mosse",
        "with-disturb-s-kcf",
        "with-disturb-s-mosse",
    ]
    kcf = cells["no-disturb-s-kcf"]
    assert [(r["file"], r["ended"], r["state"]) for r in kcf["runs"]] == [
        ("no-disturb-s-kcf.mcap", "end of run", "done"),  # the bench's
        ("no-disturb-s-kcf-r2.mcap", "shutdown", "done"),  # rovlock lock's --duration
    ]
    assert (kcf["done"], kcf["missing"]) == (2, 0)
    assert (cells["with-disturb-s-kcf"]["done"], cells["with-disturb-s-kcf"]["missing"]) == (1, 1)
    mosse = cells["with-disturb-s-mosse"]
    assert mosse["parts"] == ["with-disturb-s-mosse.mcap.part"] and mosse["missing"] == 2
    assert cells["no-disturb-s-mosse"]["runs"] == [] and cells["no-disturb-s-mosse"]["missing"] == 2
    assert doc["next"] == "no-disturb-s-mosse" and not doc["complete"]
    assert (doc["runs_done"], doc["runs_wanted"]) == (3, 8)
    assert doc["plan"]["operator"] == "ana"
    capsys.readouterr()
    assert rovlock(["plan", str(out)]) == 0
    text = capsys.readouterr().out
    assert "3 of 8 runs done" in text and "next: no-disturb-s-mosse" in text
    assert f"rovlock recover {out / 'with-disturb-s-mosse.mcap.part'}" in text
    # rovlock live --out DIR picks the campaign up at its next cell, whatever it was given
    from lockctl.cli.live import build_config
    from lockctl.cli.main import build_parser

    args = build_parser().parse_args(["live", "--out", str(out), "--tracker", "csrt"])
    cfg = build_config(args)
    assert (cfg.disturbance, cfg.object, cfg.tracker) == ("no", "s", "mosse")


def _fails(argv: list[str], capsys: pytest.CaptureFixture[str], words: str) -> None:
    capsys.readouterr()
    assert rovlock(argv) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and words in err, err


def test_bad_plans_are_one_line_and_exit_2_nothing_overwritten(tmp_path: Path, capsys) -> None:
    out = tmp_path / "pool"
    init = ["plan", "init", str(out), "--objects", "s", "--disturbances", "no"]
    _fails([*init, "--trackers", "kcf,nosuch"], capsys, "unknown tracker 'nosuch'")
    assert not (out / PLAN_FILE).exists()
    _fails([*init, "--trackers", "kcf", "--repeats", "0"], capsys, "repeats 0")
    _fails([*init, "--trackers", "kcf", "--disturbances", "storm"], capsys, "'storm'")
    assert rovlock([*init, "--trackers", "kcf"]) == 0
    good = (out / PLAN_FILE).read_bytes()
    _fails([*init, "--trackers", "csrt"], capsys, "never overwritten")
    _fails(["plan", str(out), "--repeats", "3"], capsys, "only with plan init")
    assert (out / PLAN_FILE).read_bytes() == good
    # a folder with recordings of another plan
    other = tmp_path / "other"
    other.mkdir()
    (other / "with-disturb-l-csrt.mcap").write_bytes(b"")
    _fails(["plan", "init", str(other), "--trackers", "kcf"], capsys, "another plan")
    assert not (other / PLAN_FILE).exists()
    # a plan edited into nonsense, one naming an unknown tracker: plan and live refuse it
    for text, words in (
        ("{not json", "is not JSON"),
        ('{"rovlock_plan": 7}', "format version 7"),
        (good.decode().replace('"kcf"', '"nosuch"'), "unknown tracker 'nosuch'"),
        (good.decode().replace('"repeats": 1', '"repeats": "many"'), "repeats 'many'"),
        (good.decode().replace('"runs": {}', '"runs": {"x.mcap": {}}'), "x.mcap"),
    ):
        (out / PLAN_FILE).write_text(text)
        _fails(["plan", str(out)], capsys, words)
        _fails(["live", "--out", str(out)], capsys, words)
        assert (out / PLAN_FILE).read_text() == text  # left as it was, for the operator
