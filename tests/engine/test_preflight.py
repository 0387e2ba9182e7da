"""The preflight checklist: its judgements (pure), and `rovlock vehicle --check/--set` over
real UDP against `rovlock sim` and against the fake ArduSub."""

from __future__ import annotations

import json
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from lockctl.errors import LockctlError
from lockctl.link import preflight
from lockctl.link.params import RANGES, check_value, parse_assignment, same_float32
from lockctl.link.preflight import FAIL, OK, WARN, Measured, evaluate
from tests.support.vehicle_cli import free_udp_port, rovlock, sim_vehicle

SUB_DEFAULTS = {
    "FS_PILOT_INPUT": 2.0,
    "FS_PILOT_TIMEOUT": 3.0,
    "FS_GCS_ENABLE": 2.0,
    "FS_GCS_TIMEOUT": 5.0,
    "FS_LEAK_ENABLE": 1.0,
    "JS_GAIN_DEFAULT": 0.5,
    "SYSID_MYGCS": 255.0,
    "BATT_MONITOR": 0.0,
}
GOOD = Measured(
    mode="ALT_HOLD",
    heartbeat_hz=1.0,
    link_ok=True,
    round_trips_s=[0.002] * 5,
    signing=True,
    vehicle_signs=True,
    pilot_gain=0.5,
    sticks=(6, 0, ""),  # six RC_CHANNELS followed rovlock's neutral
)


def by_name(checks: list[Any]) -> dict[str, Any]:
    return {c["name"] if isinstance(c, dict) else c.name: c for c in checks}


def status_of(params: dict[str, float], m: Measured = GOOD, **change: float) -> dict[str, str]:
    return {c.name: c.status for c in evaluate({**params, **change}, m)}


def test_pilot_input_failsafe_judgements() -> None:
    default = by_name(evaluate(SUB_DEFAULTS, GOOD))
    assert default["FS_PILOT_TIMEOUT"].status == WARN
    assert "3 s" in default["FS_PILOT_TIMEOUT"].why and "disarms" in default["FS_PILOT_TIMEOUT"].why
    assert default["FS_PILOT_INPUT"].status == OK
    assert status_of(SUB_DEFAULTS, FS_PILOT_TIMEOUT=1.0)["FS_PILOT_TIMEOUT"] == OK
    assert status_of(SUB_DEFAULTS, FS_PILOT_TIMEOUT=1.01)["FS_PILOT_TIMEOUT"] == WARN
    assert status_of(SUB_DEFAULTS, FS_PILOT_TIMEOUT=0.2)["FS_PILOT_TIMEOUT"] == WARN  # too short
    # off, the GCS failsafe still disarms after FS_GCS_TIMEOUT; with depth hold nothing does
    assert status_of(SUB_DEFAULTS, FS_PILOT_INPUT=0)["FS_PILOT_INPUT"] == WARN
    assert status_of(SUB_DEFAULTS, FS_PILOT_INPUT=0, FS_GCS_ENABLE=3)["FS_PILOT_INPUT"] == FAIL
    assert status_of(SUB_DEFAULTS, FS_PILOT_INPUT=1)["FS_PILOT_INPUT"] == WARN
    with_everything_right = status_of(SUB_DEFAULTS, FS_PILOT_TIMEOUT=1.0)
    # signing never is: ArduSub's first serial port takes unsigned commands with a key set
    assert with_everything_right.pop("signing") == WARN
    assert set(with_everything_right.values()) == {OK}, with_everything_right


def test_the_other_items() -> None:
    s = status_of
    assert s(SUB_DEFAULTS, FS_GCS_ENABLE=0)["FS_GCS_ENABLE"] == WARN
    assert s(SUB_DEFAULTS, FS_GCS_TIMEOUT=1.0)["FS_GCS_ENABLE"] == WARN
    assert s(SUB_DEFAULTS, FS_LEAK_ENABLE=0)["FS_LEAK_ENABLE"] == WARN
    assert s(SUB_DEFAULTS, SYSID_MYGCS=254)["SYSID_MYGCS"] == FAIL
    assert s({**SUB_DEFAULTS, "BATT_MONITOR": 4})["battery_failsafe"] == WARN  # no action
    assert s({**SUB_DEFAULTS, "BATT_MONITOR": 4, "BATT_FS_LOW_ACT": 2})["battery_failsafe"] == WARN
    armed_batt = {**SUB_DEFAULTS, "BATT_MONITOR": 4, "BATT_FS_LOW_ACT": 3, "BATT_LOW_VOLT": 14.0}
    assert s(armed_batt)["battery_failsafe"] == OK
    gain = by_name(evaluate(SUB_DEFAULTS, Measured(**{**GOOD.__dict__, "pilot_gain": 0.75})))
    assert gain["JS_GAIN"].status == WARN and "1.50x" in gain["JS_GAIN"].why

    def measured(**kw: Any) -> dict[str, str]:
        m = Measured(**{**GOOD.__dict__, **kw})
        return {c.name: c.status for c in evaluate(SUB_DEFAULTS, m)}

    assert measured(mode="AUTO")["mode"] == FAIL and measured(mode="ACRO")["mode"] == WARN
    assert measured(mode="MANUAL")["mode"] == OK
    assert measured(other_gcs=True)["other_gcs"] == FAIL
    assert measured(signing=False, vehicle_signs=False)["signing"] == WARN
    assert measured(link_ok=False)["heartbeat"] == FAIL
    assert measured(heartbeat_hz=0.5)["heartbeat"] == WARN
    assert measured(round_trips_s=[0.2] * 3)["round_trip"] == WARN
    assert measured(round_trips_s=[0.6] * 3)["round_trip"] == FAIL
    assert measured(round_trips_s=[])["round_trip"] == WARN
    # nothing reported is never "ok" for the failsafes
    empty = {c.name: c.status for c in evaluate({}, GOOD)}
    assert empty["FS_PILOT_INPUT"] == WARN and empty["FS_PILOT_TIMEOUT"] == WARN
    checks = evaluate(SUB_DEFAULTS, Measured(**{**GOOD.__dict__, "mode": "GUIDED"}))
    assert preflight.worst(checks) == FAIL and "mode fail" in preflight.summary(checks)
    assert json.loads(json.dumps(preflight.to_json(checks)))["status"] == FAIL


def test_set_parsing_and_ranges() -> None:
    assert parse_assignment("fs_pilot_timeout=1.0") == ("FS_PILOT_TIMEOUT", 1.0)
    for bad in ("FS_PILOT_TIMEOUT", "=1", "FS_PILOT_TIMEOUT=fast", "FS_PILOT_TIMEOUT=nan"):
        with pytest.raises(LockctlError):
            parse_assignment(bad)
    check_value("FS_PILOT_TIMEOUT", 0.1)
    check_value("FS_PILOT_TIMEOUT", 3.0)
    refused = (
        ("FS_PILOT_TIMEOUT", 3.5),
        ("FS_PILOT_TIMEOUT", 0.05),
        ("FS_PILOT_INPUT", 3),
        ("FS_PILOT_INPUT", 1.5),
        ("BATT_FS_LOW_ACT", 1),
        ("JS_GAIN_DEFAULT", 1.2),
        ("SYSID_MYGCS", 255),
        ("NOT_A_PARAM", 1),
    )
    for name, value in refused:
        with pytest.raises(LockctlError):
            check_value(name, value)
    assert all(r.source for r in RANGES.values())
    assert same_float32(0.1, 0.10000000149011612) and not same_float32(1.0, 1.1)


@pytest.fixture
def sim_url() -> Iterator[str]:
    with sim_vehicle() as url:
        yield url


def test_check_and_set_against_the_simulator(sim_url: str, tmp_path: Path) -> None:
    base = ("vehicle", "--vehicle", sim_url, "--check", "--json", "--watch", "1.2")
    res = rovlock(*base, "--timeout", "30")
    assert res.returncode == 0, res.stderr  # warnings only
    out = json.loads(res.stdout)
    checks = by_name(out["checks"])
    assert checks["FS_PILOT_TIMEOUT"]["status"] == WARN and checks["FS_PILOT_TIMEOUT"]["value"] == 3
    assert "3 s" in checks["FS_PILOT_TIMEOUT"]["why"]
    assert checks["FS_PILOT_INPUT"]["status"] == OK and checks["mode"]["value"] == "MANUAL"
    assert checks["heartbeat"]["status"] == OK and 0.8 < checks["heartbeat"]["value"] < 1.3
    assert checks["round_trip"]["status"] == OK and 0 < checks["round_trip"]["value"] < 100
    assert {c["status"] for c in out["checks"]} <= {OK, WARN} and out["check"] == WARN

    res = rovlock(*base, "--set", "FS_PILOT_TIMEOUT=1.0")
    assert res.returncode == 0, res.stderr
    out = json.loads(res.stdout)
    assert out["actions"][0] == {
        "action": "set",
        "name": "FS_PILOT_TIMEOUT",
        "ok": True,
        "answer": "FS_PILOT_TIMEOUT = 1 (read back)",
    }
    assert by_name(out["checks"])["FS_PILOT_TIMEOUT"]["status"] == OK
    assert out["params"]["FS_PILOT_TIMEOUT"] == 1.0

    res = rovlock(*base, "--set", "FS_PILOT_INPUT=0", "--set", "FS_GCS_ENABLE=0", "--arm")
    assert res.returncode == 1, res.stderr
    out = json.loads(res.stdout)
    assert by_name(out["checks"])["FS_PILOT_INPUT"]["status"] == FAIL and out["check"] == FAIL
    arm = [a for a in out["actions"] if a["action"] == "arm"][0]
    assert not arm["ok"] and "FS_PILOT_INPUT fail" in arm["answer"] and out["armed"] is False

    # `lock --arm` checks on connect and refuses, before any thrust or recording
    res = rovlock(
        "lock",
        "--vehicle",
        sim_url,
        "--video",
        f"rtp://127.0.0.1:{free_udp_port()}",
        "--roi",
        "10,10,50,50",
        "--arm",
        "--duration",
        "1",
        "--out",
        str(tmp_path),
    )
    assert res.returncode == 2, res.stderr
    assert "not arming: preflight fail: FS_PILOT_INPUT fail" in res.stderr
    assert "--force" in res.stderr and len(res.stderr.strip().splitlines()) == 1
    assert not list(tmp_path.iterdir())

    # the text form: one line per item, the status first
    res = rovlock("vehicle", "--vehicle", sim_url, "--check", "--watch", "1.2")
    assert res.returncode == 1
    assert any(line.split()[:2] == ["FAIL", "FS_PILOT_INPUT"] for line in res.stdout.splitlines())

    # out of ArduSub's range, or not a parameter rovlock sets: refused before anything is sent
    for bad, match in (
        ("FS_PILOT_TIMEOUT=5", "outside ArduSub's documented range (0.1..3 s)"),
        ("SYSID_MYGCS=1", "not a parameter rovlock sets"),
        ("FS_PILOT_TIMEOUT", "expected NAME=VALUE"),
    ):
        res = rovlock("vehicle", "--vehicle", sim_url, "--set", bad)
        assert res.returncode == 2 and match in res.stderr, res.stderr
        assert len(res.stderr.strip().splitlines()) == 1


def test_set_against_a_vehicle_that_ignores_it(fake) -> None:
    # the fake answers reads but ignores PARAM_SET: the read-back shows the old value
    res = rovlock(
        "vehicle", "--vehicle", fake.url, "--set", "FS_PILOT_TIMEOUT=1", "--json", "--watch", "0.2"
    )
    assert res.returncode == 1, res.stderr
    act = json.loads(res.stdout)["actions"][0]
    assert not act["ok"] and "kept FS_PILOT_TIMEOUT = 3" in act["answer"]
    assert fake.params["FS_PILOT_TIMEOUT"] == 3.0
    # a name in rovlock's table that this vehicle does not have: bad input, one line
    res = rovlock("vehicle", "--vehicle", fake.url, "--set", "JS_THR_GAIN=1", "--watch", "0.2")
    assert res.returncode == 2 and "has no parameter JS_THR_GAIN" in res.stderr


class _Engine:
    """What `rovlock lock`'s arming step uses of an engine."""

    def __init__(self, fail: bool) -> None:
        params = {**SUB_DEFAULTS, "FS_PILOT_INPUT": 0.0 if fail else 2.0}
        params["FS_GCS_ENABLE"] = 0.0 if fail else 2.0  # nothing disarms a dead topside's
        self.preflight = type("P", (), {"checks": lambda _self: evaluate(params, GOOD)})()
        self.calls: list[str] = []

    def set_mode(self, mode: str) -> None:
        self.calls.append(f"mode {mode}")

    def arm(self) -> None:
        self.calls.append("arm")


def test_lock_arms_on_a_fail_only_with_force() -> None:
    import argparse
    import io

    from lockctl.cli.lock import _prepare

    def args(force: bool) -> argparse.Namespace:
        return argparse.Namespace(mode="MANUAL", arm=True, force=force)

    out = io.StringIO()
    eng = _Engine(fail=True)
    with pytest.raises(LockctlError, match="not arming: preflight fail: FS_PILOT_INPUT fail"):
        _prepare(eng, args(False), False, out)
    assert eng.calls == ["mode MANUAL"]  # the mode first, so the check sees it
    assert out.getvalue().startswith("preflight fail: FS_PILOT_INPUT fail")
    _prepare(eng, args(True), False, out)
    assert eng.calls[-1] == "arm"
    ok = _Engine(fail=False)
    _prepare(ok, args(False), False, out)
    assert ok.calls == ["mode MANUAL", "arm"]


def test_check_against_a_vehicle_without_timesync_or_failsafe_disarm(fake) -> None:
    res = rovlock("vehicle", "--vehicle", fake.url, "--check", "--json", "--watch", "0.2")
    assert res.returncode == 0, res.stderr  # warnings only
    checks = by_name(json.loads(res.stdout)["checks"])
    assert checks["round_trip"]["status"] == WARN and checks["round_trip"]["value"] is None
    assert checks["FS_PILOT_INPUT"]["status"] == WARN  # the fake only warns (1)
    assert checks["FS_GCS_ENABLE"]["value"] is None  # not reported: never "ok"
    assert checks["FS_GCS_ENABLE"]["status"] == WARN
