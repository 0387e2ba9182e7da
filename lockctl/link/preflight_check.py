"""A preflight item (:class:`Check`) and its statuses, shared by the rules' modules."""

from __future__ import annotations

from typing import Any, NamedTuple

OK, WARN, FAIL = "ok", "warn", "fail"
RANK = {OK: 0, WARN: 1, FAIL: 2}


class Check(NamedTuple):
    name: str
    status: str  # ok | warn | fail
    value: Any  # JSON-able: a number, a string, or None when the vehicle did not report it
    why: str

    def to_dict(self) -> dict[str, Any]:
        return {"name": self.name, "status": self.status, "value": self.value, "why": self.why}


def _int(v: float | None) -> int | None:
    """An enumeration parameter as the integer it is (PARAM_VALUE carries floats)."""
    return None if v is None else int(round(v))
