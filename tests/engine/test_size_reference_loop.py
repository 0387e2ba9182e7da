"""Closed loop in virtual time: LockCore with MOSSE on the simulator's structure.

Driven as ``replay/bench/closed_loop.py`` drives it (render, JPEG round trip, step, send the
command, advance one frame period), without the benchmark's compute-cost model.  With the
operator's ROI as the reference MOSSE's snapped window gives a constant dS that the surge
integrator winds up on and the vehicle backs away; with the tracker's own box it holds.
"""

from __future__ import annotations

import math

from lockctl.core.control import DEFAULT_GAINS, NEUTRAL
from lockctl.core.lock_core import REF_TRACKER, CoreFrame, LockCore
from lockctl.sim.config import SimConfig
from lockctl.sim.lockstep import Lockstep
from lockctl.video.frames import decode_jpeg, encode_jpeg

SECONDS = 10.0
LOCK_S = 0.5


def closed_loop(*, operator_reference: bool) -> tuple[float, float, LockCore]:
    """(max true displacement m, median |dS| px, core) over SECONDS after the lock."""
    cfg = SimConfig(object="s", disturbance="no", seed=0)
    sim = Lockstep(cfg)
    sim.set_mode("ALT_HOLD")
    assert sim.arm()
    period = cfg.frame_period_ns
    while sim.time_ns < LOCK_S * 1e9:
        sim.manual_control(*NEUTRAL)
        sim.advance(period)
    core = LockCore(tracker="mosse", gains=DEFAULT_GAINS, seed=0)
    truth = sim.truth()
    assert truth.box is not None and truth.visible
    core.lock(
        CoreFrame(0, sim.time_ns, decode_jpeg(encode_jpeg(sim.render()))),
        truth.box,
        sim.attitude(),
        sim.time_ns,
    )
    if operator_reference:  # the old rule: deviations against the operator's ROI
        core.track_ref = core.ref_box
    x0, y0, z0 = truth.x, truth.y, truth.z
    worst, ds = 0.0, []
    cmd = NEUTRAL
    for k in range(1, round(SECONDS * cfg.fps) + 1):
        sim.manual_control(*cmd)
        sim.advance(period)
        img = decode_jpeg(encode_jpeg(sim.render()))
        out = core.step(CoreFrame(k, sim.time_ns, img), sim.attitude(), sim.time_ns)
        assert out.state == "locked", out.failure
        cmd = out.command
        ds.append(abs(out.deviation.ds))
        t = sim.truth()
        worst = max(worst, math.sqrt((t.x - x0) ** 2 + (t.y - y0) ** 2 + (t.z - z0) ** 2))
    sim.manual_control(*NEUTRAL)
    return worst, sorted(ds)[len(ds) // 2], core


def test_mosse_holds_the_vehicle_on_the_structure() -> None:
    fixed, ds_fixed, core = closed_loop(operator_reference=False)
    old, ds_old, old_core = closed_loop(operator_reference=True)
    assert core.ref_source == REF_TRACKER and core.track_ref != core.ref_box
    print(
        f"max displacement {fixed:.3f} m (median |dS| {ds_fixed:.2f} px); "
        f"operator's ROI as reference: {old:.3f} m ({ds_old:.2f} px)"
    )
    # 0.13 m measured: the scene drifts ~0.13 m in 10 s with neutral commands alone
    assert fixed < 0.2
    assert old > 3 * fixed  # the same loop with the old reference does drift
