"""SIGTERM and SIGHUP during `rovlock bench` end it cleanly (a real subprocess, real
signals, real files): during a run, the run's file stays `NAME.mcap.part` and no report is
written; during the report, the report is finished first; a rerun into the folder says what
the `.part` is and what to do, instead of "exist already" (issue 28, "Bench and report")."""

from __future__ import annotations

import json
import signal
import subprocess
import time
from pathlib import Path

from tests.support.bench_argv import one_run
from tests.support.fault_helpers import ENV, LOCKCTL_INTERRUPTIBLE, one_line, rovlock

REPORT = ("summary.json", "summary.csv", "table.md", "stats.csv", "manifest.json", "wall.json")


def _bench(out: Path, duration: float, jobs: int) -> subprocess.Popen[str]:
    args = one_run(out, tracker="mosse,kcf", duration=duration, extra=("--jobs", str(jobs)))
    return subprocess.Popen(
        [*LOCKCTL_INTERRUPTIBLE, *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=ENV,
    )


def _workers(pid: int) -> list[int]:
    """The bench's worker processes (children of ``pid`` started by multiprocessing)."""
    out = []
    for entry in Path("/proc").iterdir():
        try:
            stat = (entry / "stat").read_text()
            cmd = (entry / "cmdline").read_bytes()
        except (OSError, ValueError):
            continue
        if int(stat.rsplit(")", 1)[1].split()[1]) == pid and b"spawn_main" in cmd:
            out.append(int(entry.name))
    return out


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


def _wait_for(cond: object, timeout: float) -> None:
    deadline = time.monotonic() + timeout
    while not cond():  # type: ignore[operator]
        assert time.monotonic() < deadline, "timed out"
        time.sleep(0.02)


def test_sigterm_during_a_run_keeps_the_part_and_writes_no_report(tmp_path: Path) -> None:
    out = tmp_path / "b"
    part = out / "no-disturb-s-mosse.mcap.part"
    # two worker processes, each running one of the runs (30 s of virtual time each)
    proc = _bench(out, 30, jobs=2)
    _wait_for(part.exists, 90)
    time.sleep(0.3)
    workers = _workers(proc.pid)
    assert len(workers) == 2, workers
    proc.send_signal(signal.SIGTERM)  # to rovlock alone, as `kill` does
    _, err = proc.communicate(timeout=60)
    _wait_for(lambda: not any(_alive(w) for w in workers), 10)  # no worker left running
    assert proc.returncode == 128 + signal.SIGTERM, err
    assert "stopped by SIGTERM" in err and "Traceback" not in err
    left = sorted(p.name for p in out.iterdir())
    assert "costs.json" in left and part.name in left, left
    # no half report, no short run published as .mcap: the stopped runs stay .part
    assert all(n == "costs.json" or n.endswith(".mcap.part") for n in left), left
    res = rovlock(*one_run(out, tracker="mosse,kcf", duration=30))
    one_line(res, 2, " is there: a bench into")
    assert "rovlock recover" in res.stderr and "exist already" not in res.stderr
    rec = rovlock("recover", str(part), "-o", str(tmp_path / "r.mcap"))
    assert rec.returncode == 0, rec.stderr
    assert sorted(p.name for p in out.iterdir()) == left  # nothing changed by the refusal


def test_sighup_during_the_report_finishes_the_report_first(tmp_path: Path) -> None:
    out = tmp_path / "b"
    proc = _bench(out, 1, jobs=1)
    assert proc.stderr is not None
    lines = []
    while not (lines and lines[-1].startswith("[2/2")):
        line = proc.stderr.readline()
        assert line, lines
        lines.append(line)
    # the runs are done; the report takes over a second (plots, stats, the dataset index)
    time.sleep(0.2)  # past the line's own print: a signal there is one during the runs
    assert proc.poll() is None
    proc.send_signal(signal.SIGHUP)
    out_text, err = proc.communicate(timeout=120)
    assert proc.returncode == 128 + signal.SIGHUP, err
    assert "the report was completed first" in err, (err, sorted(p.name for p in out.iterdir()))
    assert "stopped by SIGHUP" in err
    for name in REPORT:
        assert (out / name).stat().st_size > 0, name
    assert len(json.loads((out / "summary.json").read_text())) == 2
    assert not list(out.glob("*.part")) and out_text == ""
