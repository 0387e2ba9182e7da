"""A plugin's faults outside ``update``, through the real ``rovlock`` (subprocesses, real
files): its ``print`` under ``--json``, NaN/infinite params, bad seeds, a params that raises,
seeds OpenCV cannot take, a ``module:function`` factory with an underscore, and an entry
point that claims a built-in's name (issue 28, "Plugins")."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from recorder.read.reader import open_recording
from tests.support.bench_argv import one_run

LOCK_S = 120


def _run(args: list[str], env: dict[str, str], cwd: Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "lockctl", *args],
        capture_output=True,
        text=True,
        env=env,
        cwd=cwd,
        timeout=LOCK_S,
    )


def _lock(tracker: str, out: Path, *extra: str) -> list[str]:
    return ["lock", "--vehicle", "sim", "--tracker", tracker, "--roi", "auto",
            "--duration", "1.5", "--out", str(out), *extra]  # fmt: skip


def _one_line_2(p: subprocess.CompletedProcess[str], *says: str) -> None:
    assert p.returncode == 2, p.stderr
    last = p.stderr.strip().splitlines()[-1]
    assert "Traceback" not in p.stderr and "internal error" not in p.stderr, p.stderr
    for word in says:
        assert word in last, last


def test_a_plugins_print_keeps_lock_and_bench_json_parseable(plugin_env, tmp_path) -> None:
    p = _run(_lock("hostile_trackers:Printer", tmp_path / "rec", "--json"), plugin_env, tmp_path)
    assert p.returncode == 0, p.stderr
    doc = json.loads(p.stdout)  # the whole of stdout is the one JSON object
    assert Path(doc["file"]).name == "no-disturb-s-printer.mcap" and doc["processed"] > 10
    assert "PLUGIN SAYS HELLO ON STDOUT" in p.stderr  # said, on stderr
    # the bench measures the plugin's cost, then runs it in worker processes (--jobs 2)
    out = tmp_path / "bench"
    args = one_run(out, tracker="hostile_trackers:Printer,mosse", extra=("--jobs", "2"))
    p = _run([*args, "--json"], plugin_env, tmp_path)
    assert p.returncode == 0, p.stderr
    rows = json.loads(p.stdout)
    assert sorted(r["tracker"] for r in rows) == ["mosse", "printer"]
    assert "PLUGIN SAYS HELLO" in p.stderr


def test_nan_and_infinite_params_are_refused_up_front(plugin_env, tmp_path) -> None:
    rec = tmp_path / "rec"
    for value in ("NaN", "Infinity", "[1, 1e999]"):
        p = _run(_lock("kcf", rec, "--tracker-param", f"a={value}"), plugin_env, tmp_path)
        _one_line_2(p, "--tracker-param", "not a finite number")
        assert "preflight" not in p.stderr  # refused before the simulator started
    p = _run(_lock("hostile_trackers:NanParam", rec), plugin_env, tmp_path)
    _one_line_2(p, "tracker nanparam", "thr", "not a finite number")
    p = _run(one_run(tmp_path / "b", tracker="hostile_trackers:NanParam"), plugin_env, tmp_path)
    _one_line_2(p, "tracker nanparam", "not a finite number")
    assert not list(rec.glob("*.mcap*")) and not (tmp_path / "b").exists()


@pytest.mark.parametrize(
    ("factory", "says"),
    [
        ("BadSeeds", "seed 'a' is 'not-an-int'"),
        ("HugeSeed", "not a whole number from 0 to 2147483647"),
        ("ParamsRaises", "its params raised RuntimeError: params property raises"),
    ],
)
def test_bad_seeds_or_a_params_that_raises_are_one_line(plugin_env, tmp_path, factory, says):
    rec = tmp_path / "rec"
    p = _run(_lock(f"hostile_trackers:{factory}", rec), plugin_env, tmp_path)
    _one_line_2(p, says)
    assert not list(rec.glob("*.mcap*"))  # nothing recorded


def test_seeds_too_large_for_opencv_are_refused_up_front(plugin_env, tmp_path) -> None:
    p = _run(_lock("mosse", tmp_path / "rec", "--seed", str(2**32)), plugin_env, tmp_path)
    _one_line_2(p, "--seed 4294967296", "2147483647")
    assert "preflight" not in p.stderr
    out = tmp_path / "bench"
    p = _run(one_run(out, extra=("--seeds", "99999999999999999999")), plugin_env, tmp_path)
    _one_line_2(p, "--seeds 99999999999999999999 is too large")
    assert not out.exists()  # no empty report


def test_a_factory_function_with_an_underscore_is_accepted(plugin_env, tmp_path) -> None:
    rec = tmp_path / "rec"
    p = _run(_lock("hostile_trackers:make_tracker", rec, "--json"), plugin_env, tmp_path)
    assert p.returncode == 0, p.stderr
    doc = json.loads(p.stdout)
    assert Path(doc["file"]).name == "no-disturb-s-maketracker.mcap"
    with open_recording(doc["file"]) as r:
        assert r.metadata["tracker"]["spec"] == "hostile_trackers:make_tracker"


def test_an_entry_point_named_like_a_built_in_is_refused(plugin_env, tmp_path) -> None:
    site = tmp_path / "site"
    info = site / "shadow_plug-1.0.dist-info"
    info.mkdir(parents=True)
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: shadow-plug\nVersion: 1.0\n")
    (info / "entry_points.txt").write_text("[rovlock.trackers]\nkcf = hostile_trackers:Printer\n")
    env = {**plugin_env, "PYTHONPATH": f"{site}{os.pathsep}{plugin_env['PYTHONPATH']}"}
    p = _run(["trackers", "--json"], env, tmp_path)
    assert p.returncode == 0, p.stderr
    kcf = next(e for e in json.loads(p.stdout)["plugins"] if e["name"] == "kcf")
    assert kcf["loads"] is False and kcf["distribution"] == "shadow-plug"
    assert "built-in's name" in kcf["error"] and "hostile_trackers:Printer" in kcf["error"]
    p = _run(_lock("kcf", tmp_path / "rec"), env, tmp_path)
    _one_line_2(p, "ambiguous", "shadow-plug", "rovlock would run the built-in", "rename")
    assert "preflight" not in p.stderr
    p = _run(_lock("mosse", tmp_path / "rec", "--json"), env, tmp_path)  # the others work
    assert p.returncode == 0, p.stderr
