"""The preflight check: what the vehicle will do if the topside dies, before any thrust.

rovlock sends neutral on every exit path it controls, but a killed or hung topside, or a
cut tether, leaves ArduSub on the last MANUAL_CONTROL until its own failsafes act.  Measured
against ArduSub SITL (ArduPilot 90700977c5; docs/engine.md, "The preflight check"): after
a kill -9 of the ground station it kept the last command for 2.98 s (FS_PILOT_TIMEOUT
3 s), then "Lost manual control" and a disarm; with FS_PILOT_INPUT 0 it never stops.

:func:`evaluate` (in :mod:`lockctl.link.preflight_rules`, with every threshold as a named
constant and its reason; docs/engine.md lists them) turns the vehicle's parameters and
what the link measured into a list of :class:`Check` (``ok`` / ``warn`` / ``fail``, the
value, a one-line why); it is pure.  :class:`Preflight` and :func:`run` gather its inputs
from an open :class:`lockctl.link.vehicle.VehicleLink`; :func:`summary` and :func:`to_json` say
the result.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

from lockctl.link.preflight_rules import FAIL, OK, RANK, WARN, Check, Measured, evaluate

__all__ = [
    "FAIL",
    "OK",
    "WARN",
    "Check",
    "Measured",
    "Preflight",
    "checks_of",
    "evaluate",
    "pairs_of",
    "run",
    "summary",
    "to_json",
    "worst",
]


def worst(checks: Sequence[Check]) -> str:
    return max((c.status for c in checks), key=RANK.__getitem__, default=OK)


def summary(checks: Sequence[Check]) -> str:
    """One line: the overall status and the names of what is not ok."""
    bad = [c for c in checks if c.status != OK]
    if not bad:
        return f"preflight ok ({len(checks)} checks)"
    names = ", ".join(f"{c.name} {c.status}" for c in sorted(bad, key=lambda c: -RANK[c.status]))
    return f"preflight {worst(checks)}: {names}"


def to_json(checks: Sequence[Check]) -> dict[str, Any]:
    return {"status": worst(checks), "checks": [c.to_dict() for c in checks]}


class Preflight:
    """The check of one open link: the parameters and round trips are measured once
    (:meth:`measure`, network, at connect); :meth:`checks` re-reads the link's state (mode,
    heartbeat, other GCS, pilot gain) each time, so it is cheap and current."""

    def __init__(self, link: Any, *, signing: bool) -> None:
        self.link, self.signing = link, signing
        self.params: dict[str, float] = {}
        self.round_trips_s: list[float] = []

    def measure(
        self,
        params: Mapping[str, float] | None = None,
        *,
        samples: int = 5,
        timeout_s: float = 0.5,
    ) -> Preflight:
        """``params``: what the caller has just read (else they are read here).  Returns self."""
        from lockctl.link.params import PARAM_NAMES

        self.params = dict(
            params if params is not None else self.link.read_params(PARAM_NAMES, timeout_s=1.5)
        )
        rtts: list[float] = []
        for _ in range(samples):
            ts1 = self.link.send_timesync()
            got = self.link.timesync_answer(ts1, timeout_s)
            if got is None and not rtts:
                break  # a vehicle that does not answer TIMESYNC costs one timeout, not five
            if got is not None:
                rtts.append((got - ts1) / 1e9)
        self.round_trips_s = rtts
        return self

    def checks(self) -> list[Check]:
        link = self.link
        st = link.status()
        params = {**self.params, **{k: v for k, v in st.params.items() if k in self.params}}
        m = Measured(
            mode=st.mode,
            heartbeat_hz=st.heartbeat_hz,
            link_ok=st.link_ok,
            round_trips_s=self.round_trips_s,
            other_gcs=st.other_gcs,
            signing=self.signing,
            vehicle_signs=bool(link.vehicle_signs),
            pilot_gain=link.pilot_gain,
            sticks=tuple(getattr(st, "sticks", (0, 0, ""))),  # type: ignore[arg-type]
        )
        return evaluate(params, m)


def checks_of(pf: Preflight | None) -> list[Check]:
    """The checklist now; [] before a link was checked."""
    return pf.checks() if pf is not None else []


def pairs_of(pf: Preflight | None) -> tuple[tuple[str, str], ...]:
    """(item, status) of each item: what an engine snapshot carries."""
    return tuple((c.name, c.status) for c in checks_of(pf))


def run(link: Any, *, signing: bool, samples: int = 5) -> list[Check]:
    """Measure and evaluate once (``rovlock vehicle --check``)."""
    pf = Preflight(link, signing=signing)
    pf.measure(samples=samples)
    return pf.checks()
