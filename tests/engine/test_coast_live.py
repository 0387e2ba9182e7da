"""``--policy coast`` live: `rovlock lock` against the real simulator (its own process, UDP
on 127.0.0.1) with TLD, whose box collapses within the first seconds on the structure
(issue 24).  The paused lock is said as such while neutral is sent, and ends on the
coast timeout: what the status lines, the TUI's snapshot and the recording show."""

from __future__ import annotations

import json
from pathlib import Path

from recorder.read.reader import open_recording
from recorder.records import EventRecord
from tests.support.cli import rovlock


def test_a_coasting_lock_says_so_while_neutral_is_sent(tmp_path: Path) -> None:
    res = rovlock(
        "lock",
        "--vehicle",
        "sim",
        "--tracker",
        "tld",
        "--policy",
        "coast",
        "--roi",
        "auto",
        "--duration",
        "8",
        "--out",
        str(tmp_path),
        "--json",
        "--status-every",
        "0.25",
        timeout=180,
    )
    assert res.returncode == 0, res.stderr
    out = json.loads(res.stdout)
    with open_recording(out["file"]) as rec:
        kinds = [r.kind for r in rec.records(["/lock/event"]) if isinstance(r, EventRecord)]
    assert "track_coast" in kinds, kinds  # the precondition: TLD's box failed a check
    coasting = [line for line in res.stderr.splitlines() if " coasting " in line]
    assert coasting, res.stderr  # said as coasting, not "locked"
    for line in coasting:
        assert "cmd=0,0,500,0" in line and "alerts=TRACK COASTING" in line, line
    if "track_resume" not in kinds:  # TLD's box rarely comes back: the coast timed out
        assert out["fail"] and out["fail_reason"] == "coast_timeout", out
