"""What a running engine changes beyond itself, and how each change is undone.

Two settings keep the frame-to-command path short on a busy machine (docs/engine.md,
"Process-wide settings", has the figures), and neither belongs to the engine object:

- **The GIL switch interval** (``sys.setswitchinterval``) belongs to the interpreter.
  Several Python threads share the GIL; at the default 5 ms a frame can wait that long
  for the control thread to run.  ``EngineConfig.switch_interval_s`` (default
  :data:`SWITCH_INTERVAL_S`; None leaves the interpreter's alone) is held from
  ``Engine.start()`` to ``Engine.close()``, on every path out of both.  Holds are counted
  process-wide: the first saves the interpreter's value, the last release restores it, so
  two engines in one process (a test, a notebook) cannot restore it under each other.
- **SCHED_FIFO for the control thread** belongs to the OS thread the engine starts
  (``rovlock-control``), which ends with the engine: nothing else in the process changes
  and nothing is left to restore.  ``EngineConfig.realtime=False`` (or ``ROVLOCK_RT=0``
  in the environment, for the CLI) turns it off.

The MAVLink 2 choice pymavlink reads from ``MAVLINK20`` is the link's, made where the
link is created (:func:`lockctl.link.base.mavlink2_connection`).
"""

from __future__ import annotations

import os
import sys
import threading
from collections.abc import Callable

from lockctl.core.lock_core import LockCore

#: the switch interval an engine runs with by default, seconds
SWITCH_INTERVAL_S = 0.0005

_lock = threading.Lock()
_holds = 0
_saved = 0.0


def hold_switch_interval(seconds: float) -> Callable[[], None]:
    """Lower the interpreter's GIL switch interval to ``seconds`` (never raise it) until
    the returned release is called (idempotent); the last release restores the value the
    first hold found."""
    global _holds, _saved
    with _lock:
        if _holds == 0:
            _saved = sys.getswitchinterval()
        _holds += 1
        sys.setswitchinterval(min(sys.getswitchinterval(), seconds))
    released = False

    def release() -> None:
        global _holds
        nonlocal released
        with _lock:
            if released:
                return
            released = True
            _holds -= 1
            if _holds == 0:
                sys.setswitchinterval(_saved)

    return release


def _set_fifo(on: bool) -> bool:
    """SCHED_FIFO (on) or SCHED_OTHER for the calling thread; False when not permitted."""
    try:
        if on:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(10))
        else:
            os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))
    except (AttributeError, OSError):
        return False
    return True


def realtime_wanted(configured: bool) -> bool:
    """``EngineConfig.realtime``, unless ``ROVLOCK_RT=0`` turns it off."""
    return configured and os.environ.get("ROVLOCK_RT", "1") != "0"


def realtime_priority(core: LockCore) -> bool:
    """Run the calling (control) thread SCHED_FIFO while it waits for a frame and while
    it turns the tracker's answer into a command, as real-time controllers do: on a busy
    machine the frame's command is then not queued behind other processes.  The
    tracker's CPU-bound update runs at normal priority (dropped and taken back around it,
    two syscalls), so a slow tracker cannot starve the video thread or the machine.
    Needs root or CAP_SYS_NICE and two cores; otherwise nothing changes (False)."""
    if (os.cpu_count() or 1) < 2 or not _set_fifo(True):
        return False

    def normal() -> None:
        _set_fifo(False)

    def fifo() -> None:
        _set_fifo(True)

    core.around_update = (normal, fifo)
    return True
