"""``rovlock bench --policies stop,trust``: each cell under both lost-track policies, side
by side, the policy recorded in every recording's metadata and lock_start."""

from __future__ import annotations

import json
from pathlib import Path

import pandas as pd
import pytest

from lockctl.cli.main import main


def test_policies_stop_and_trust_give_both_rows(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from recorder.read.reader import open_recording

    out = tmp_path / "pol"
    argv = ["bench", "--trackers", "tld", "--objects", "s", "--disturbances", "no"]
    argv += ["--duration", "2", "--policies", "stop,trust", "--out", str(out)]
    assert main(argv) == 0
    printed = capsys.readouterr()
    assert "| no-disturb-s | tld | stop |" in printed.out
    both = pd.read_csv(out / "policies.csv")
    table = both[both["experiment"] == "no-disturb-s"].set_index("policy")
    assert list(table.index) == ["stop", "trust"] and (table["runs"] == 1).all()
    # TLD's box collapses within the first second: stop ends the lock on it, trust does not
    assert table.loc["stop", "stops"] == 1 and table.loc["trust", "stops"] == 0
    assert table.loc["stop", "fail_reasons"] == "shrink 1"
    # the stop was not a loss of the object (the box sat inside the target): not lost
    assert table.loc["stop", "lost_object"] == table.loc["stop", "tracker_fails"] == 0
    # the whole plan, per tracker and policy, last: here the one experiment again
    whole = both[both["experiment"] == "all"].set_index("policy")
    assert list(both["experiment"]) == ["no-disturb-s", "no-disturb-s", "all", "all"]
    cols = ["runs", "system_fails", "tracker_fails", "lost_object", "stops", "fail_reasons"]
    assert whole[cols].equals(table[cols])
    assert "no-disturb-s-tld.mcap: system FAIL (shrink" in printed.err
    for policy in ("stop", "trust"):
        folder = out / f"policy-{policy}"
        with open_recording(folder / "no-disturb-s-tld.mcap") as rec:
            assert rec.metadata["tracker"]["policy"] == policy
            assert rec.metadata["bench"]["policy"] == policy
        summary = json.loads((folder / "summary.json").read_text())
        assert summary[0]["policy"] == policy
        assert (folder / "detector.csv").is_file()
    assert "| no-disturb-s | tld | trust |" in (out / "policies.md").read_text()


def test_bad_policies_are_refused(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["bench", "--policies", "stop,drift", "--out", str(tmp_path / "x")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--policies" in err[0]
    assert not (tmp_path / "x").exists()
