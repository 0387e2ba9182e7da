"""A message whose bytes pass the chunk CRC but do not decode (``damage.bad_cdr``): one
line and exit 1 from ``info``, a marked run from ``replay``, never a wrong record."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import pytest

from lockctl.cli.main import main
from recorder.errors import DamagedError
from recorder.read.reader import open_recording
from replay.source import load_session
from tests.support.damage import bad_cdr


def test_a_message_that_does_not_decode_is_damage(
    clean: Callable[[str], Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    src = clean("no-disturb-s-kcf.mcap")
    bad = bad_cdr(src, tmp_path / src.name, "/lock/track")
    with open_recording(bad) as rec:
        assert rec.verify() == []  # the CRC holds: only decoding shows it
        why = r"message /lock/track \(log time .*\): a rovlock_msgs/msg/Track does not"
        with pytest.raises(DamagedError, match=why):
            list(rec.records(["/lock/track"]))
        with open_recording(src) as good:
            want = list(good.records(["/lock/track"]))
        assert list(rec.records(["/lock/track"], skip_damaged=True)) == want[1:]
    assert main(["info", str(bad)]) == 1
    out, err = capsys.readouterr()
    assert "DAMAGED      message /lock/track" in out and len(err.strip().splitlines()) == 1
    log = load_session(bad)
    assert any(n.startswith("DAMAGED message /lock/track") for n in log.notes)
    assert len(log.tracks) == len(want) - 1 and log.segments
