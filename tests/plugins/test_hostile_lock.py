"""Hostile plugin trackers (tests/plugins/hostile_updates.py) against `rovlock lock`: a real
process with the real simulator over loopback UDP.  Each must end the lock with the fault
named, neutral on that very frame and after it (the MANUAL_CONTROL rovlock sent, recorded
in /vehicle/mavlink: the last command is held for at most the link's TTL while an update
runs), the recording finished, and the process ending by itself at its
duration or within a second of SIGTERM, however the plugin misbehaves."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from lockctl.core.control import NEUTRAL
from recorder.read.reader import open_recording
from recorder.records import CommandRecord, EventRecord, MavlinkRecord, TrackRecord

START_S = 90  # the simulator's and the worker's start on a loaded 2-core machine


def _lock(tracker: str, out: Path, *extra: str) -> subprocess.Popen[str]:
    args = ["lock", "--vehicle", "sim", "--tracker", tracker, "--roi", "auto", "--out", str(out)]
    return subprocess.Popen(
        [sys.executable, "-m", "lockctl", *args, "--json", "--status-every", "0", *extra],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


class _Watch:
    """The process's stderr read in a thread: when the lock began (the 'locked on' line)."""

    def __init__(self, proc: subprocess.Popen[str]) -> None:
        self.proc, self.lines, self.locked_at = proc, list[str](), 0.0
        self._t = threading.Thread(target=self._read, daemon=True)
        self._t.start()

    def _read(self) -> None:
        assert self.proc.stderr is not None
        for line in self.proc.stderr:
            self.lines.append(line)
            if line.startswith("locked on") and not self.locked_at:
                self.locked_at = time.monotonic()

    def wait_locked(self) -> None:
        end = time.monotonic() + START_S
        while not self.locked_at and time.monotonic() < end and self.proc.poll() is None:
            time.sleep(0.02)
        assert self.locked_at, "".join(self.lines)

    def finish(self, timeout: float) -> tuple[int, dict, float]:
        """(exit status, the JSON summary, seconds from the lock to the exit)."""
        assert self.proc.stdout is not None
        try:
            out, _ = self.proc.communicate(timeout=timeout)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()
            raise AssertionError("did not end: " + "".join(self.lines)) from None
        ended = time.monotonic()
        self._t.join(5)
        return self.proc.returncode, json.loads(out), ended - self.locked_at


def _manual(rec: MavlinkRecord) -> tuple[int, int, int, int] | None:
    if not rec.outgoing or rec.msgname != "MANUAL_CONTROL":
        return None
    msg = mavlink2.MAVLink(None).decode(bytearray(rec.data))
    return (msg.x, msg.y, msg.z, msg.r)


def _check_recording(path: Path, reason: str, says: str) -> EventRecord:
    """Finished (no .part), the fault named in track_lost and /lock/track, and nothing but
    neutral from the failed frame on: the commands and the MANUAL_CONTROL sent."""
    assert path.exists() and not path.with_name(path.name + ".part").exists()
    with open_recording(path) as rec:
        meta = rec.metadata["tracker"]
        ttl_ns = round(rec.metadata["control"]["command_ttl_s"] * 1e9)
        topics = ["/lock/event", "/lock/command", "/lock/track", "/vehicle/mavlink"]
        recs = list(rec.records(topics))
    assert meta["deadline_s"] > 0 and meta["isolation"] == "process"
    lost = [r for r in recs if isinstance(r, EventRecord) and r.kind == "track_lost"]
    assert len(lost) == 1, lost
    detail = json.loads(lost[0].detail)
    assert detail["reason"] == reason and says in detail["error"], detail
    bad = next(r for r in recs if isinstance(r, TrackRecord) and r.failure)
    assert bad.failure == reason and bad.frame_seq == lost[0].frame_seq
    cmds = [r for r in recs if isinstance(r, CommandRecord) and r.frame_seq >= bad.frame_seq]
    assert cmds and all((r.x, r.y, r.z, r.r) == tuple(NEUTRAL) for r in cmds)
    sent = [
        (r.stamp_ns, m)
        for r in recs
        if isinstance(r, MavlinkRecord) and (m := _manual(r)) is not None
    ]
    # the event is stamped when the failed update began: while it ran, the link repeated
    # the last command for its TTL (0.5 s), then neutral on its own; the failure then
    # holds neutral (50 ms: one repeat already on its way)
    after = [m for t, m in sent if t > lost[0].stamp_ns + ttl_ns + 50_000_000]
    assert after and all(m == tuple(NEUTRAL) for m in after), after[:5]
    stop = [r for r in recs if isinstance(r, EventRecord) and r.kind == "lock_stop"]
    assert stop and json.loads(stop[-1].detail)["was"] == "lost"
    return lost[0]


@pytest.mark.timeout(300)
def test_a_plugin_that_exits_or_sleeps_ends_the_lock_and_lock_ends_at_its_duration(
    plugin_env, tmp_path
) -> None:
    """SystemExit in update: a failure `exception` naming it (the campaign: the control
    thread died, `locked` to the end, exit 0, nothing recorded).  5 s per update with the
    default 1 s deadline: `timeout`, and the session ends at its 3 s (it ran 78 s for a
    4 s session)."""
    runs = {
        "exits": ("hostile_updates:Exits", "exception", "SystemExit: 3"),
        "sleeps": ("hostile_updates:Sleeps", "timeout", "1 s deadline"),
    }
    watches = {}
    for name, (spec, _, _) in runs.items():  # one after the other: two simulators at once
        watch = _Watch(_lock(spec, tmp_path / name, "--duration", "3"))
        watch.wait_locked()
        watches[name] = watch.finish(START_S)
    for name, (_, reason, says) in runs.items():
        code, summary, took = watches[name]
        assert code == 0, summary
        assert summary["fail"] is True and summary["fail_reason"] == reason, summary
        assert took < 3 + 2.0, took  # the duration, then neutral, the file and the summary
        _check_recording(Path(summary["file"]), reason, says)


@pytest.mark.timeout(300)
def test_a_plugin_that_never_returns_is_stopped_by_sigterm_within_a_second(
    plugin_env, tmp_path
) -> None:
    """An update that never returns, with a deadline longer than the wait: SIGTERM ends the
    session within a second (the campaign: SIGTERM and SIGINT ignored, only SIGKILL, a
    .part left); the update is cancelled, recorded as `timeout` with who cancelled it."""
    watch = _Watch(
        _lock("hostile_updates:Blocks", tmp_path, "--duration", "60", "--tracker-deadline", "30")
    )
    watch.wait_locked()
    time.sleep(2.0)  # its fourth update has begun by now (30 fps) and will never return
    sent = time.monotonic()
    watch.proc.send_signal(signal.SIGTERM)
    code, summary, _ = watch.finish(START_S)
    took = time.monotonic() - sent
    assert code == 128 + signal.SIGTERM and summary["stopped_by"] == "SIGTERM", summary
    assert took < 1.0 + 0.5, took  # 0.5 s for the interpreter's exit on a loaded machine
    assert summary["fail_reason"] == "timeout"
    says = "cancelled by the operator's shutdown"
    lost = _check_recording(Path(summary["file"]), "timeout", says)
    assert json.loads(lost.detail)["first_update"] is False


@pytest.mark.timeout(300)
def test_a_plugin_that_vanishes_or_prints_keeps_json_and_control(plugin_env, tmp_path) -> None:
    """os._exit in update: `exception`, how the worker ended; a plugin that prints leaves
    `--json` stdout parseable (its lines go to stderr)."""
    watch = _Watch(_lock("hostile_updates:Vanishes", tmp_path / "v", "--duration", "2"))
    watch.wait_locked()
    code, summary, _ = watch.finish(START_S)
    assert code == 0 and summary["fail_reason"] == "exception", summary
    _check_recording(Path(summary["file"]), "exception", "exited with status 7")
    watch = _Watch(_lock("hostile_updates:Prints", tmp_path / "p", "--duration", "2"))
    watch.wait_locked()
    code, summary, _ = watch.finish(START_S)  # json.loads of the whole stdout
    assert code == 0 and summary["fail"] is False and summary["processed"] > 5, summary
    assert any("HELLO FROM THE PLUGIN" in line for line in watch.lines)
