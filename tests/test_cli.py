from __future__ import annotations

import subprocess
import sys

import pytest

from lockctl import __version__
from lockctl.cli.main import COMMANDS, build_parser, main


def test_version(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        main(["--version"])
    assert exc.value.code == 0
    assert capsys.readouterr().out.strip() == f"rovlock {__version__}"


def test_no_command_prints_help_and_fails(capsys: pytest.CaptureFixture[str]) -> None:
    assert main([]) == 2
    assert "usage: rovlock" in capsys.readouterr().out


@pytest.mark.parametrize("name", sorted(COMMANDS))
def test_every_subcommand_documents_an_example(name: str) -> None:
    parser = build_parser()
    sub = next(a for a in parser._actions if a.dest == "command")
    text = sub.choices[name].format_help()  # type: ignore[attr-defined]
    assert f"rovlock {name}" in text.split("example", 1)[-1], f"{name} --help has no example"


def test_console_script_runs() -> None:
    out = subprocess.run(
        [sys.executable, "-m", "lockctl", "--help"], capture_output=True, text=True, timeout=60
    )
    assert out.returncode == 0
    for name in COMMANDS:
        assert name in out.stdout
