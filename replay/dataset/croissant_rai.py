"""The Responsible AI (``rai:``) fields of ``croissant.json`` that rovlock can fill in.

How the data was collected (simulator or vehicle, the paper's protocol, the time frame
the manifest rows span), what was annotated and how, its limitations and biases,
personal information and intended uses: ``rai_fields(rows, generated_by)``, used by
``replay.dataset.croissant.build_croissant``.
"""

from __future__ import annotations

import datetime as _dt
from typing import Any


def _timeframe(rows: list[dict[str, Any]]) -> str:
    starts = [int(r["start_ns"]) for r in rows if r.get("start_ns")]
    if not starts:
        return "unknown"
    ends = [
        int(r["start_ns"]) + int(float(r.get("duration_s") or 0) * 1e9)
        for r in rows
        if r.get("start_ns")
    ]

    def iso(ns: int) -> str:
        return _dt.datetime.fromtimestamp(ns / 1e9, _dt.UTC).isoformat(timespec="seconds")

    return f"{iso(min(starts))} to {iso(max(ends))}"


def rai_fields(rows: list[dict[str, Any]], generated_by: str) -> dict[str, str]:
    """The ``rai:`` fields of croissant.json for the manifest rows (simulator and vehicle
    recordings are described each when there are some)."""
    sims = sum(1 for r in rows if r.get("simulator"))
    real = len(rows) - sims
    where = []
    if sims:
        where.append(
            f"{sims} in rovlock's simulator of a BlueROV2 in a pool (rendered camera, "
            "ArduSub-like autopilot, seeded disturbances, ground truth)"
        )
    if real:
        where.append(
            f"{real} with a real BlueROV2 (ArduSub) on a tether, camera and MAVLink "
            "recorded live at the topside computer"
        )
    limits = [
        "Each recording is one closed-loop run: the camera view depends on the tracker and "
        "controller that ran live, so a replayed tracker sees the live run's motion, not its own.",
        "Boxes are tracker outputs, not human annotations; a box can be wrong while the tracker "
        "reports success (the failure criterion in the manifest judges that).",
    ]
    if sims:
        limits.append(
            "Simulator recordings come from a rendered pool scene with a simplified "
            "vehicle and water model: their figures are not pool figures and the "
            "simulator is not tuned to reproduce them."
        )
    if real:
        limits.append(
            "Vehicle recordings come from one pool, two targets and a few lighting "
            "conditions; turbidity, currents and targets of other sites differ."
        )
    return {
        "rai:dataCollection": (
            f"Recorded with {generated_by} during vision-based position-locking sessions: "
            "the operator draws a box on a target, a one-shot tracker follows it, four PI "
            "loops send MANUAL_CONTROL thrust commands, under no disturbance, bubbles, or "
            "pushes (the paper's protocol). Recordings: " + "; ".join(where) + "."
        ),
        "rai:dataCollectionType": "Simulation"
        if not real
        else ("Experiments" if not sims else "Experiments; Simulation"),
        "rai:dataCollectionTimeframe": _timeframe(rows),
        "rai:dataCollectionRawData": (
            "Camera frames exactly as the tracker decoded them (H.264 packets as streamed, or "
            "JPEG), MAVLink frames in and out, attitude, every tracker output, deviation, "
            "command and event, in MCAP files with embedded message definitions."
        ),
        "rai:dataAnnotationProtocol": (
            "No human labelling: the reference box is drawn by the operator once per lock; "
            "tracked boxes are the tracker's output; on simulator recordings /sim/truth holds "
            "the true pose and the true projected target box."
        ),
        "rai:dataLimitations": " ".join(limits),
        "rai:dataBiases": (
            "Two target objects (a beam structure and a ladder) and the trackers of OpenCV's "
            "contrib build; results favour trackers suited to these textures and distances."
        ),
        "rai:personalSensitiveInformation": (
            "None intended: underwater views of a pool and its targets"
            + ("; vehicle recordings may show pool staff or divers." if real else ".")
        ),
        "rai:dataUseCases": (
            "Re-evaluating object trackers for closed-loop position locking (replay any "
            "tracker on the recorded frames), studying the controller, and benchmarking."
        ),
    }
