"""Bad input is one line and exit 2, before anything connects or is written."""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

from lockctl.cli.main import COMMANDS
from tests.support.export_recordings import write_recording
from tests.support.fault_helpers import ENV, one_line, rovlock

NOT_UTF8 = b'\xff\xfe{\x00"x\x00"\x00'  # UTF-16 with a BOM, as a Windows editor saves


@pytest.mark.parametrize(
    ("args", "what"),
    [
        (["lock", "--gains", "{f}"], "gains file"),
        (["live", "--gains", "{f}"], "gains file"),
        (["bench", "--gains", "{f}", "--duration", "5"], "gains file"),
        (["bench", "--costs", "{f}", "--duration", "5"], "costs file"),
    ],
)
def test_a_gains_or_costs_file_that_is_not_utf8(tmp_path: Path, args: list[str], what: str) -> None:
    bad = tmp_path / "file.json"
    bad.write_bytes(NOT_UTF8)
    res = rovlock(*[a.replace("{f}", str(bad)) for a in args], "--out", str(tmp_path / "o"))
    one_line(res, 2, f"{what} {bad} is not UTF-8")
    assert not (tmp_path / "o").exists() or not any((tmp_path / "o").iterdir())


def test_an_sdp_file_that_is_not_utf8(tmp_path: Path) -> None:
    bad = tmp_path / "cam.sdp"
    bad.write_bytes(NOT_UTF8)
    res = rovlock(
        "lock",
        "--vehicle",
        "udpin:127.0.0.1:9",
        "--video",
        str(bad),
        "--roi",
        "1,1,10,10",
        "--link-timeout",
        "0.2",
        "--out",
        str(tmp_path),
    )
    assert res.returncode == 2 and "Traceback" not in res.stderr, res.stderr


@pytest.mark.parametrize("name", sorted(set(COMMANDS) | {"dataset index", "dataset check"}))
def test_an_unknown_option_prints_the_subcommands_usage(name: str, tmp_path: Path) -> None:
    words = name.split()
    res = rovlock(*words, "--nope", str(tmp_path), timeout=60)
    assert res.returncode == 2, res.stderr
    assert f"usage: rovlock {name} " in res.stderr, res.stderr
    assert res.stderr.strip().splitlines()[-1].startswith(f"rovlock {name}: error:")


@pytest.mark.parametrize(
    ("args", "text"),
    [
        (["lock", "--link-timeout", "0"], "--link-timeout 0 must be"),
        (["lock", "--link-timeout", "-1"], "--link-timeout -1 must be"),
        (["lock", "--link-timeout", "nan"], "--link-timeout nan must be"),
        (["lock", "--status-every", "-1"], "--status-every -1 must be"),
        (["lock", "--duration", "inf"], "--duration inf must be"),
        (["vehicle", "--timeout", "0"], "--timeout 0 must be"),
        (["vehicle", "--timeout", "-3"], "--timeout -3 must be"),
        (["vehicle", "--watch", "-1"], "--watch -1 must be"),
        (
            ["lock", "--vehicle", "udpin:127.0.0.1:9", "--roi", "1,1,9,9", "--mode", "NOPE"],
            "unknown mode 'NOPE'",
        ),
    ],
)
def test_numeric_options_and_modes_are_checked_before_connecting(
    args: list[str], text: str, tmp_path: Path
) -> None:
    t0 = time.monotonic()
    res = rovlock(*args, "--out", str(tmp_path)) if args[0] == "lock" else rovlock(*args)
    one_line(res, 2, text)
    assert time.monotonic() - t0 < 15  # never waited for a vehicle (the default 5 s + startup)
    assert not any(tmp_path.iterdir())


def test_vehicle_bad_mode_is_refused_at_once_and_json_says_so() -> None:
    t0 = time.monotonic()
    # nothing listens there: had it connected first, it would wait the 30 s for a heartbeat
    res = rovlock(
        "vehicle", "--vehicle", "udpin:127.0.0.1:9", "--timeout", "30", "--mode", "NOPE", "--json"
    )
    one_line(res, 2, "unknown mode 'NOPE'")
    assert time.monotonic() - t0 < 25
    import json

    answer = json.loads(res.stdout)
    assert answer["ok"] is False and "unknown mode" in answer["error"]


def test_vehicle_json_without_a_heartbeat_prints_a_json_error(tmp_path: Path) -> None:
    from tests.support.engine_fakes import free_udp_port

    url = f"udpin:127.0.0.1:{free_udp_port()}"
    res = rovlock("vehicle", "--vehicle", url, "--timeout", "0.5", "--json")
    one_line(res, 2, "no heartbeat")
    import json

    answer = json.loads(res.stdout)
    assert answer == {"url": url, "ok": False, "error": answer["error"]}
    assert "no heartbeat" in answer["error"]


def _closed_pipe_run(*args: str) -> subprocess.CompletedProcess[bytes]:
    """``rovlock ARGS`` writing into a pipe whose reader has gone (``| head -0``)."""
    read, write = os.pipe()
    os.close(read)
    try:
        return subprocess.run(
            [sys.executable, "-m", "lockctl", *args],
            stdout=write,
            stderr=subprocess.PIPE,
            timeout=60,
            env=ENV,
        )
    finally:
        os.close(write)


@pytest.fixture(scope="module")
def recording(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return write_recording(tmp_path_factory.mktemp("rec"))


@pytest.mark.parametrize(
    ("args", "status"),
    # 141 = 128 + SIGPIPE, what a shell shows for `cat big | head -1`; argparse's help
    # printer swallows the broken pipe itself and ends as it would have (0; 2 for no command)
    [
        (["info", "{rec}"], 141),
        (["info", "{rec}", "--json"], 141),
        (["trackers"], 141),
        (["--help"], 0),
        (["info", "--help"], 0),
        ([], 2),
    ],
)
def test_a_closed_pipe_ends_quietly_like_a_unix_tool(
    args: list[str], status: int, recording: Path
) -> None:
    res = _closed_pipe_run(*[a.replace("{rec}", str(recording)) for a in args])
    assert res.stderr == b"", res.stderr.decode()
    assert res.returncode == status


def test_info_into_head_prints_its_first_line_and_nothing_else(recording: Path) -> None:
    cmd = f"{sys.executable} -m lockctl info {recording} | head -1"
    res = subprocess.run(["sh", "-c", cmd], capture_output=True, text=True, timeout=60, env=ENV)
    assert res.returncode == 0 and res.stderr == "", res.stderr
    assert len(res.stdout.splitlines()) == 1 and recording.name in res.stdout
