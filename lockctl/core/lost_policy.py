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


def ignored(policy: str, reason: str) -> bool:
    """Whether ``reason`` is no failure at all under ``policy`` (``trust``'s shrink, ...)."""
    return bool(reason) and policy == "trust" and not stops(policy, reason)
