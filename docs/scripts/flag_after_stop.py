"""What a tracker did after the stop that ended a bench run: was its flag a loss?

    python docs/scripts/flag_after_stop.py RECORDING TRACKER STOP_FRAME [--after N]

Re-runs TRACKER on the recording from its lock as the bench ran it (the recorded ROI,
working size and seed; the frames the live tracker processed until the stop), then updates
it on every frame past the stop, its own flag ignored, and prints per frame from two
before the stop: the tracker's flag and the IoU of its box with the simulator's true box.
The frames after the stop are those of the stopped (neutral) vehicle, so this tells how
long the flag lasted and whether the box was still on the target, not what the lock would
have done.  Used for docs/bench.md's account of the false stops (issue 24).
"""

from __future__ import annotations

import argparse

from lockctl.core.tracking import TrackerRun
from lockctl.geometry import Box
from lockctl.video.frames import decode_jpeg
from replay.source import iter_frames, load_session


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("recording")
    ap.add_argument("tracker")
    ap.add_argument("stop_frame", type=int)
    ap.add_argument("--after", type=int, default=15, help="frames past the stop [15]")
    args = ap.parse_args()
    log = load_session(args.recording)
    seg = log.segments[0]
    run: TrackerRun | None = None
    for fr in iter_frames(log):
        if fr.seq < seg.start_seq:
            continue
        img = decode_jpeg(fr.data)
        if run is None:
            run = TrackerRun.start(
                args.tracker, img, seg.roi, work_size=seg.working_size, seed=seg.seed
            )
            continue
        if fr.seq < args.stop_frame and fr.seq not in log.tracks:
            continue  # the live pace until the stop
        st = run.update(img)
        truth = log.truth.get(fr.seq)
        iou = Box(*truth.box).iou(st.box) if truth is not None else float("nan")
        if fr.seq >= args.stop_frame - 2:
            print(f"frame {fr.seq}: {'ok' if st.tracker_ok else 'FLAG'} IoU {iou:.2f}")
        if fr.seq >= args.stop_frame + args.after:
            break
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
