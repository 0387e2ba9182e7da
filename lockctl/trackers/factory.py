"""Every tracker is made here: a built-in, a plugin (entry point or ``module:attribute``)
or the simulator's oracle, by name, the same way (``create_tracker``); and a tracker's
default parameters (``default_params``).  Above the registry, which resolves names, and
the OpenCV built-ins."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from lockctl.errors import LockctlError
from lockctl.geometry import Box
from lockctl.trackers.opencv import TRACKER_NAMES, TruthTracker, builtin_params, check_seed
from lockctl.trackers.protocol import Tracker, one_line
from lockctl.trackers.registry import resolve


def default_params(name: str) -> dict[str, Any]:
    """OpenCV's default parameters of a tracker (empty for MOSSE and TLD: none exposed;
    a plugin's defaults are its own: empty here).  An unknown name is an error."""
    if name == "truth":
        return {}
    if name not in TRACKER_NAMES:
        resolve(name)
        return {}
    return builtin_params(name)


def create_tracker(
    name: str,
    *,
    params: dict[str, Any] | None = None,
    seed: int = 0,
    truth: Callable[[], Box | None] | None = None,
) -> Tracker:
    """A tracker by name or spec (a built-in, a plugin's entry point, ``module:attribute``;
    see lockctl.trackers.registry) in its host; ``truth`` needs ``truth=fn`` giving the true
    box or None.  Every tracker, built-in or plugin, is made here the same way: the
    factory with the parameters, then ``seed(n)`` when it has one."""
    if name == "truth":
        if truth is None:
            msg = "tracker truth needs the simulator's truth function (simulator only)"
            raise LockctlError(msg)
        if params:
            msg = "tracker truth takes no parameters"
            raise LockctlError(msg)
        return Tracker(TruthTracker(truth), name="truth")
    check_seed(seed, "tracker seed")
    src = resolve(name)
    impl = _call(src.name, "factory", lambda: src.factory(**dict(params or {})))
    seeder = getattr(impl, "seed", None)
    if callable(seeder):
        _call(src.name, "seed()", lambda: seeder(seed))
    host = Tracker(
        impl,
        name=src.name,
        spec=src.spec,
        source=src,
        params=params,
        seed=seed if callable(seeder) else None,
    )
    host.check_recordable()  # params and seeds as the metadata will read them
    return host


def _call(name: str, what: str, fn: Callable[[], Any]) -> Any:
    """A plugin's factory or seed() call; its fault becomes one line (LockctlError)."""
    try:
        return fn()
    except LockctlError:
        raise
    except Exception as exc:  # noqa: BLE001 - a plugin's fault, said in one line
        msg = f"tracker {name}: {what} raised {one_line(exc)}"
        raise LockctlError(msg) from None
