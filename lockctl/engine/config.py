"""What the engine is asked to do (EngineConfig) and what it reports (EngineSnapshot)."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from lockctl.core.control import DEFAULT_GAINS, Gains, ManualControl
from lockctl.core.deviation import Deviation
from lockctl.core.lock_state import LockState
from lockctl.engine.tuning import SWITCH_INTERVAL_S
from lockctl.errors import LockctlError
from lockctl.geometry import Box
from lockctl.link.vehicle import parse_url
from lockctl.trackers.isolation import DEADLINE_S, check_deadline
from lockctl.trackers.opencv import check_seed
from lockctl.trackers.protocol import check_finite
from lockctl.trackers.registry import choices, is_known
from lockctl.video.sources import open_source
from recorder.errors import RecorderError
from recorder.naming import AcquisitionName


@dataclass(frozen=True)
class EngineConfig:
    vehicle: str = "sim"  # "sim" or a pymavlink URL
    video: str | None = None  # None: the simulator's stream / BlueOS default
    out_dir: Path = Path("recordings")
    tracker: str = "csrt"
    object: str = "s"  # s | l | own code
    disturbance: str = "no"  # no | bubble | with
    gains: Gains = DEFAULT_GAINS
    seed: int = 0
    work_size: tuple[int, int] | None = None  # tracker working size, None = camera size
    signing_key: Path | None = None
    tracker_params: dict[str, Any] | None = None  # --tracker-param KEY=VALUE
    # every tracker update's deadline (s): a later one is the frame's failure "timeout";
    # a plugin's worker process is killed there (lockctl.trackers.isolation)
    tracker_deadline_s: float = DEADLINE_S
    policy: str = "stop"  # the lost-track policy: stop | coast | trust (lockctl.core.lost_policy)
    # process-wide settings while the engine runs (lockctl/engine/tuning.py): the GIL
    # switch interval held from start to close (None: the interpreter's is left alone),
    # and SCHED_FIFO for the control thread where permitted (ROVLOCK_RT=0 also turns it off)
    switch_interval_s: float | None = SWITCH_INTERVAL_S
    realtime: bool = True


@dataclass(frozen=True)
class EngineSnapshot:
    state: LockState
    vehicle: str  # "built-in simulator" or the URL
    link_ok: bool
    armed: bool
    mode: str
    yaw: float
    depth: float
    heartbeat_age_s: float
    tracker: str
    processed_fps: float
    latency_ms: float
    frame_seq: int
    frame_size: tuple[int, int]
    ref_box: Box | None
    box: Box | None
    deviation: Deviation | None
    command: ManualControl
    recording: str | None  # acquisition file name being (or to be) written
    rec_duration_s: float
    rec_bytes: int
    rec_frames: int
    rec_drops: int
    alerts: tuple[str, ...]  # the texts of lockctl.engine.alerts.Alert, oldest first
    object: str
    disturbance: str
    gains: Gains
    # the RTP receive counters (lockctl.video.rtp_source.counters); empty for other sources
    video_counters: dict[str, int] = field(default_factory=dict)
    preflight: tuple[tuple[str, str], ...] = ()  # (item, ok|warn|fail), lockctl.link.preflight
    #: locked but paused by the ``coast`` policy (LockCore.coasting): neutral, tracker going on
    coasting: bool = False


def trackers_for(vehicle: str) -> tuple[str, ...]:
    """The trackers a session with this vehicle can use (the oracle needs the simulator),
    plugins included (lockctl.trackers.registry)."""
    return choices(vehicle == "sim")


def check_tracker(name: str, vehicle: str) -> None:
    if name != "truth" and not is_known(name):
        msg = f"unknown tracker {name!r}: one of {', '.join(trackers_for(vehicle))}"
        raise LockctlError(msg)
    if name == "truth" and vehicle != "sim":
        msg = "tracker 'truth' is the simulator's oracle: it needs --vehicle sim"
        raise LockctlError(msg)


def check_experiment(disturbance: str, object: str, tracker: str) -> None:
    try:
        AcquisitionName(disturbance, object, tracker)
    except RecorderError as exc:  # say it as ours
        raise LockctlError(str(exc)) from None


def validate_config(config: EngineConfig) -> None:
    """One-line LockctlError for bad input, before anything is started."""
    from lockctl.core.lost_policy import check_policy

    check_policy(config.policy)
    check_tracker(config.tracker, config.vehicle)
    check_seed(config.seed, "--seed")  # the tracker's seed too: OpenCV takes a C int
    if config.tracker_params:
        check_finite(config.tracker_params, "--tracker-param")
    check_experiment(config.disturbance, config.object, config.tracker)
    if config.vehicle != "sim":
        parse_url(config.vehicle)
    if config.video is not None:
        open_source(config.video)  # parses only; nothing is opened
    if config.work_size is not None and (
        len(config.work_size) != 2 or min(int(v) for v in config.work_size) < 16
    ):
        msg = f"working size {config.work_size!r} must be (width, height), each >= 16"
        raise LockctlError(msg)
    check_deadline(config.tracker_deadline_s)
    s = config.switch_interval_s
    if s is not None and not (0 < s < 1):
        msg = f"switch interval {s!r} s must be in (0, 1) (None leaves the interpreter's)"
        raise LockctlError(msg)
