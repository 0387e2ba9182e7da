"""Finding a tracker by what the user wrote: a built-in, a plugin's entry point, or module:attr.

Wherever a tracker is named (``lock --tracker``, the live setup screen, ``replay
--trackers``, ``bench --trackers``), ``resolve(spec)`` accepts:

- a built-in name (``csrt``, ... and the simulator's ``truth``);
- the name of an entry point in the group ``rovlock.trackers`` of any installed
  distribution (``[project.entry-points."rovlock.trackers"] ncc = "rovlock_ncc:NCCTracker"``):
  the entry point's name is the tracker's name;
- ``module:attribute`` (``attribute`` may be dotted): any importable factory; its name is
  the factory's ``name`` attribute, else the attribute's last part in lowercase with its
  underscores dropped (``mypkg.trackers:make_tracker`` is ``maketracker``).

A built-in's name always means the built-in; an entry point that claims one (``kcf =
mypkg:Tracker``) is listed by ``rovlock trackers`` as not loading, and naming the built-in
while such an entry point is installed is refused (the user could not tell which runs): the
message says to rename the entry point or to give the plugin as ``module:attribute``.

A name is lowercase letters and digits, starts with a letter, at most 32 characters, is
not ``rN`` (the repeat suffix of the acquisition name) and not a built-in's name.  A
``module:attribute`` tracker, once resolved, is known in this process by its name too, so
the engine and the recorder can go on with the short name.  Every failure is one line
(LockctlError) naming the spec and, for an entry point, its distribution.
"""

from __future__ import annotations

import importlib
import importlib.metadata as md
import json
import re
import threading
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from typing import Any, NamedTuple

from lockctl.errors import LockctlError
from lockctl.trackers.opencv import ALL_TRACKERS, TRACKER_NAMES, builtin_factory
from lockctl.trackers.protocol import check_finite, one_line

GROUP = "rovlock.trackers"
NAME_RE = re.compile(r"(?!r[0-9]+$)[a-z][a-z0-9]{0,31}")
BUILTIN = "builtin"
ENTRY_POINT = "entry_point"
MODULE = "module"


@dataclass(frozen=True)
class TrackerSource:
    """Where a tracker comes from: enough to record it and to create it again elsewhere."""

    spec: str  # what resolves it again: the built-in's or entry point's name, module:attr
    name: str  # the acquisition-name part
    kind: str  # builtin | entry_point | module
    distribution: str = ""  # the installed distribution that provides it ("" when none)
    version: str = ""  # the tracker's own version, else its distribution's
    factory: Callable[..., Any] = field(default=print, compare=False, repr=False)

    def provenance(self) -> dict[str, Any]:
        """What the session metadata keeps of a plugin (nothing for a built-in: its name
        says it all, and the built-ins' recordings stay as they were)."""
        if self.kind == BUILTIN:
            return {}
        return {
            "spec": self.spec,
            "kind": self.kind,
            "distribution": self.distribution,
            "version": self.version,
        }


class PluginInfo(NamedTuple):
    name: str
    spec: str  # module:attr of the entry point's value
    distribution: str
    version: str
    loads: bool
    error: str = ""  # one line, when it does not load


_LOCK = threading.Lock()
_RESOLVED: dict[str, TrackerSource] = {}  # by spec
_BY_NAME: dict[str, TrackerSource] = {}  # module:attr trackers by name (this process)


def _entry_points() -> list[md.EntryPoint]:
    return sorted(md.entry_points(group=GROUP), key=lambda e: (e.name, e.value))


def _dist(ep: md.EntryPoint) -> tuple[str, str]:
    dist = getattr(ep, "dist", None)
    if dist is None:
        return "", ""
    return str(dist.metadata["Name"] or dist.name), str(dist.version or "")


def check_name(name: Any, where: str) -> str:
    if not isinstance(name, str) or not NAME_RE.fullmatch(name):
        msg = (
            f"tracker name {name!r} ({where}) must be lowercase letters and digits, start "
            "with a letter, at most 32 characters and not rN"
        )
        raise LockctlError(msg)
    if name in ALL_TRACKERS:
        msg = f"tracker name {name!r} ({where}) is a built-in's name: choose another"
        raise LockctlError(msg)
    return name


def default_name(attr: str) -> str:
    """The name of a ``module:attribute`` factory without its own ``name``: the attribute's
    last part in lowercase, underscores dropped (``make_tracker`` -> ``maketracker``)."""
    return attr.rsplit(".", 1)[-1].lower().replace("_", "")


def _shadowing(name: str) -> list[md.EntryPoint]:
    """The entry points that claim a built-in's ``name`` (never used: the built-in wins)."""
    try:
        return [e for e in _entry_points() if e.name == name]
    except Exception:  # noqa: BLE001 - a broken metadata folder must not break the built-ins
        return []


def _refuse_shadow(name: str, eps: list[md.EntryPoint]) -> None:
    who = ", ".join(f"{_dist(e)[0] or '?'} ({e.value})" for e in eps)
    msg = (
        f"tracker {name!r} is ambiguous: the built-in and an entry point of {who}; "
        f"rovlock would run the built-in, so it refuses both: rename the entry point "
        f"(lowercase letters and digits, not a built-in's name) or give the plugin as "
        f"{eps[0].value}"
    )
    raise LockctlError(msg)


def _version(factory: Any, fallback: str) -> str:
    own = getattr(factory, "version", None)
    return str(own) if isinstance(own, str | int | float) and str(own) else fallback


def _from_entry_point(spec: str, eps: list[md.EntryPoint]) -> TrackerSource:
    if len(eps) > 1:
        who = ", ".join(f"{_dist(e)[0] or '?'} ({e.value})" for e in eps)
        msg = f"tracker {spec!r} is an entry point of more than one distribution: {who}"
        raise LockctlError(msg)
    ep = eps[0]
    dist, version = _dist(ep)
    check_name(spec, f"entry point of {dist or ep.value}")
    try:
        factory = ep.load()
    except Exception as exc:  # noqa: BLE001 - a broken plugin is one line, never a traceback
        msg = f"tracker {spec!r} ({dist} {version}, {ep.value}) cannot be loaded: {one_line(exc)}"
        raise LockctlError(msg) from None
    if not callable(factory):
        msg = f"tracker {spec!r} ({dist} {version}): {ep.value} is not a callable factory"
        raise LockctlError(msg)
    return TrackerSource(spec, spec, ENTRY_POINT, dist, _version(factory, version), factory)


def _from_module(spec: str) -> TrackerSource:
    mod_name, _, attr = spec.partition(":")
    if not mod_name or not attr:
        msg = f"tracker {spec!r}: write module:attribute, e.g. mypkg.trackers:make_tracker"
        raise LockctlError(msg)
    try:
        obj: Any = importlib.import_module(mod_name)
        module = obj
        for part in attr.split("."):
            obj = getattr(obj, part)
    except Exception as exc:  # noqa: BLE001 - ImportError, AttributeError or the module's own
        msg = f"tracker {spec!r} cannot be loaded: {one_line(exc)}"
        raise LockctlError(msg) from None
    if not callable(obj):
        msg = f"tracker {spec!r} is not a callable factory"
        raise LockctlError(msg)
    name = getattr(obj, "name", None)
    name = name if isinstance(name, str) else default_name(attr)
    check_name(name, spec)
    dists = md.packages_distributions().get(mod_name.split(".", 1)[0]) or []
    dist = dists[0] if dists else ""
    version = ""
    if dist:
        try:
            version = md.version(dist)
        except md.PackageNotFoundError:
            version = ""
    version = version or str(getattr(module, "__version__", "") or "")
    return TrackerSource(spec, name, MODULE, dist, _version(obj, version), obj)


def resolve(spec: str) -> TrackerSource:
    """The tracker ``spec`` names (see the module docstring); LockctlError in one line."""
    if not isinstance(spec, str) or not spec.strip():
        msg = f"tracker {spec!r}: give a name or module:attribute"
        raise LockctlError(msg)
    spec = spec.strip()
    with _LOCK:
        hit = _RESOLVED.get(spec) or _BY_NAME.get(spec)
    if hit is not None:
        return hit
    if spec in ALL_TRACKERS and (shadow := _shadowing(spec)):
        _refuse_shadow(spec, shadow)
    if spec in TRACKER_NAMES:
        import cv2

        src = TrackerSource(
            spec, spec, BUILTIN, "rovlock", f"opencv {cv2.__version__}", builtin_factory(spec)
        )
    elif spec == "truth":
        msg = "tracker truth is the simulator's oracle: create it with its truth function"
        raise LockctlError(msg)
    elif ":" in spec:
        src = _from_module(spec)
    else:
        eps = [e for e in _entry_points() if e.name == spec]
        if not eps:
            known = ", ".join(choices(True))
            msg = f"unknown tracker {spec!r}: choose one of {known} or module:attribute"
            raise LockctlError(msg)
        src = _from_entry_point(spec, eps)
    with _LOCK:
        if src.kind == MODULE:
            other = _BY_NAME.get(src.name)
            if other is not None and other.spec != spec:
                msg = f"tracker name {src.name!r} of {spec!r} is already {other.spec!r}"
                raise LockctlError(msg)
            _BY_NAME[src.name] = src
        _RESOLVED[spec] = src
    return src


def forget() -> None:
    """Drop what this process resolved (tests that install and remove plugins)."""
    with _LOCK:
        _RESOLVED.clear()
        _BY_NAME.clear()


def tracker_name(spec: str) -> str:
    """The acquisition-name part of ``spec`` (``truth`` is itself)."""
    if spec == "truth":
        if shadow := _shadowing(spec):
            _refuse_shadow(spec, shadow)
        return "truth"
    return resolve(spec).name


def is_known(spec: str) -> bool:
    try:
        tracker_name(spec)
    except LockctlError:
        return False
    return True


def fixed_scale(spec: str) -> bool:
    """Whether the deviation reference is the tracker's own box on the lock frame: the
    fixed-window built-ins, and plugins whose factory says ``fixed_scale = True``."""
    from lockctl.trackers.opencv import FIXED_SCALE

    if spec == "truth":
        return False
    src = resolve(spec)
    if src.kind == BUILTIN:
        return src.name in FIXED_SCALE
    return bool(getattr(src.factory, "fixed_scale", False))


def discover() -> list[PluginInfo]:
    """Every entry point of the group, loaded to see that it works (never raises)."""
    out = []
    for ep in _entry_points():
        dist, version = _dist(ep)
        if ep.name in ALL_TRACKERS:  # the built-in wins; the plugin never runs by this name
            why = (
                f"tracker {ep.name!r} ({dist} {version}, {ep.value}) is a built-in's name: "
                f"the built-in would win, so naming it is refused; rename the entry point "
                f"or give it as {ep.value}"
            )
            out.append(PluginInfo(ep.name, ep.value, dist, version, False, why))
            continue
        try:
            src = resolve(ep.name)
        except LockctlError as exc:
            out.append(PluginInfo(ep.name, ep.value, dist, version, False, str(exc)))
            continue
        out.append(PluginInfo(ep.name, ep.value, dist, src.version, True))
    return out


def choices(simulator: bool) -> tuple[str, ...]:
    """Names to offer: the seven, ``truth`` in simulation, the plugins that load, and
    module:attribute trackers resolved in this process."""
    names = list(TRACKER_NAMES) + (["truth"] if simulator else [])
    try:
        eps = [e.name for e in _entry_points()]
    except Exception:  # noqa: BLE001 - a broken metadata folder must not break the listing
        eps = []
    for name in eps:
        if name not in names and is_known(name):
            names.append(name)
    with _LOCK:
        names.extend(n for n in _BY_NAME if n not in names)
    return tuple(names)


def recorded_spec(meta_tracker: Any, fallback: str = "") -> str:
    """The spec of a recording's tracker (its session metadata ``tracker``)."""
    if isinstance(meta_tracker, dict):
        spec = meta_tracker.get("spec") or meta_tracker.get("name")
        if isinstance(spec, str) and spec:
            return spec
    return fallback


def resolve_recorded(meta_tracker: Any, fallback: str = "") -> TrackerSource:
    """The recorded tracker, or a one-line error naming the spec and its distribution."""
    spec = recorded_spec(meta_tracker, fallback)
    try:
        return resolve(spec)
    except LockctlError as exc:
        trk = meta_tracker if isinstance(meta_tracker, dict) else {}
        dist = trk.get("distribution") or "no distribution recorded"
        version = trk.get("version") or ""
        msg = (
            f"the recorded tracker {spec!r} (from {dist} {version}".rstrip()
            + f") is not usable here: {exc}"
        )
        raise LockctlError(msg) from None


def parse_params(items: Iterable[str] | None) -> dict[str, Any]:
    """``--tracker-param KEY=VALUE`` (repeatable): VALUE read as JSON when it is JSON
    (numbers, true/false, lists), else taken as a string."""
    out: dict[str, Any] = {}
    for item in items or ():
        key, sep, text = str(item).partition("=")
        key = key.strip()
        if not sep or not key.isidentifier():
            msg = f"--tracker-param {item!r}: write KEY=VALUE, e.g. scales=5"
            raise LockctlError(msg)
        try:
            out[key] = json.loads(text)
        except ValueError:
            out[key] = text
    check_finite(out, "--tracker-param")
    return out
