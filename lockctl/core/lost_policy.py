"""What a lock does when a processed frame fails a check: the lost-track policy.

``stop`` (the default, rovlock's): the failure detector's reason ends the lock: neutral on
that very frame, state ``lost``, no thrust until the operator locks again.

``coast``: the detector's reason pauses the lock instead: neutral from that frame on, the
tracker keeps updating, and the lock resumes by itself (PI integrators reset) when the
tracker reports ok and passes every check on ``RESUME_FRAMES`` consecutive processed
frames; no thrust is ever sent from a frame that failed a check, nor from one of the
frames being counted towards the resume.  Not resumed within ``COAST_TIMEOUT_S`` of
frame time: the lock stops as under ``stop`` (reason ``coast_timeout``).  A tracker's own
fault (exception, malformed box: lockctl.trackers.protocol) stops at once.

``trust``: only what the paper's system had stops the lock: the tracker's own flag, a box
leaving the frame (``outside``) and a box that cannot steer (``degenerate``: not finite or
empty), and a tracker's own fault; ``shrink``, ``grow`` and ``jump`` are ignored (the
paper's FAIL: the vehicle drifted away with the tracker).

Under ``stop``, the tracker's own flag on its *first* update after the lock does not end
the lock: that frame is neutral (no thrust from it, the box held), and the lock goes on;
a flag on any later update stops it as before (``first_flag_grace``).  Why: nothing can
have been lost in the one frame since the operator's box, and MOSSE fails its first
update for some box sizes even after the lock's probe (lockctl.core.tracking.probe_box:
the probe updates on the lock frame, the first real update is on the next one).
Measured (issue 24, `rovlock bench --repeats 5 --policies stop,trust` at bf41a2c): MOSSE's
only false stops in the no-disturbance series, and 3 of its 14 stops in all, were this
flag at frame 16 of seed 2 on the ladder (IoU 0.91-1.00 with the truth); MOSSE updated on
(docs/bench.md) holds the target from the next frame at IoU 0.88.  ``trust`` keeps the
paper's system literally (its flag stops, the first too); ``coast`` pauses on it anyway.

Why 5 frames and 2 s: 5 consecutive good frames is 1/6 s at 30 fps, long enough that
MOSSE's single-frame PSR dips (the false stops of issue 24) do not flicker the command,
short against a 1.5 s push; 2 s is about the longest the paper's pushes keep the target
off its reference, past which the tracker has lost it rather than paused.
"""

from __future__ import annotations

from lockctl.errors import LockctlError

POLICIES = ("stop", "coast", "trust")
DEFAULT_POLICY = "stop"
RESUME_FRAMES = 5
COAST_TIMEOUT_S = 2.0
#: the reasons that stop a lock under ``trust``
TRUST_STOPS = ("tracker", "outside", "degenerate")
#: a tracker's own faults (lockctl.trackers.protocol.PLUGIN_REASONS): stop under every policy
OWN_FAULTS = ("exception", "malformed")


def check_policy(name: str) -> str:
    """``name`` if it is a policy, else a one-line LockctlError."""
    if name not in POLICIES:
        msg = f"unknown lost-track policy {name!r}: choose one of {', '.join(POLICIES)}"
        raise LockctlError(msg)
    return name


def stops(policy: str, reason: str) -> bool:
    """Whether ``reason`` (a failed check) ends the lock under ``policy`` at once."""
    if not reason:
        return False
    if policy == "trust":
        return reason in TRUST_STOPS or reason in OWN_FAULTS
    if policy == "coast":
        return reason in OWN_FAULTS
    return True


def first_flag_grace(policy: str, reason: str, first_update: bool) -> bool:
    """Whether a failed check is the tracker's own flag on its first update after the
    lock under ``stop``: a neutral frame, not the end of the lock (module doc)."""
    return policy == "stop" and reason == "tracker" and first_update


def ignored(policy: str, reason: str) -> bool:
    """Whether ``reason`` is no failure at all under ``policy`` (``trust``'s shrink, ...)."""
    return bool(reason) and policy == "trust" and not stops(policy, reason)
