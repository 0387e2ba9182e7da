"""The live engine: video in, vehicle link, the control loop and the recorder, in threads.

One :class:`Engine` builds the collaborators, owns their lifecycle and takes the
operator's actions, in two halves by job: its base class
:class:`~lockctl.engine.runtime.Runtime` (``runtime.py``: the collaborators, start and
close, the snapshot and figures; every attribute declared there once) and the operator's
actions (``engine.py``: lock, e-stop, arm, mode, gains, tracker, experiment, marks).

Collaborators (one job each; the live data flow is drawn in :mod:`lockctl.engine.live`):

- :class:`~lockctl.engine.live.VideoPump` (thread ``rovlock-video``): source -> mailbox
  -> recorder;
- :class:`~lockctl.engine.live.ControlLoop` (thread ``rovlock-control``): mailbox ->
  LockCore -> link, and the watchdog between frames;
- :class:`~lockctl.engine.watchdog.Watchdog`: the failsafes (link lost, video stalled,
  disk error -> neutral, state ``lost``);
- :class:`~lockctl.engine.recording.LiveRecorder`: the recording (writer, metadata);
- :class:`~lockctl.engine.simbridge.SimBridge`: the simulator's ground truth, with
  ``--vehicle sim`` only (the simulator itself runs in a child process, over real UDP);
- the link's own reader and sender threads (``lockctl.link.vehicle``), which repeat the command
  at 25 Hz and fall back to neutral by themselves if the control loop stops refreshing it;
  the writer's thread (``recorder.writer``);
- :mod:`~lockctl.engine.tuning`: what a running engine changes beyond itself (the GIL
  switch interval from start to close, SCHED_FIFO for the control thread), each an
  EngineConfig option.

Failsafes: track lost -> neutral on that frame; link lost or video stalled -> neutral and
state ``lost``; writer error -> neutral and a DISK ERROR alert; e-stop -> neutral and
disarm.  Every state but ``locked`` sends only neutral, and ``close`` sends neutral
before it finishes the recording.

Who imports whom inside the package (tests/engine/test_engine_imports.py fails on any
cycle, lazy imports included): ``alerts``, ``plumbing`` and ``tuning`` import nothing of
the package; ``config`` -> tuning; ``api`` (the UI's typed view of the Engine) -> config;
``recording`` -> alerts, config; ``watchdog`` -> alerts, plumbing, recording; ``live`` ->
alerts, plumbing, recording, tuning, watchdog; ``simbridge`` nothing (``simchild`` is
the simulator's process); ``runtime`` -> all of them; ``engine`` -> runtime and the
ones its actions use; only ``engine`` imports ``runtime``.  Outside it,
``lockctl.metadata`` builds the session metadata (shared with the closed-loop bench).
"""

from __future__ import annotations

from lockctl.engine.alerts import Alert
from lockctl.engine.api import EngineAPI
from lockctl.engine.config import EngineConfig, EngineSnapshot, validate_config
from lockctl.engine.engine import Engine
from lockctl.engine.watchdog import STALL_NS

__all__ = [
    "STALL_NS",
    "Alert",
    "Engine",
    "EngineAPI",
    "EngineConfig",
    "EngineSnapshot",
    "validate_config",
]
