"""How long ``rovlock bench --jobs 2`` takes to stop on SIGTERM, and what it leaves.

A bench of two 30 s runs (mosse, kcf) in a scratch folder is sent SIGTERM half a second
after its first run's ``.part`` appears; printed per trial: the exit status (143), the
seconds from the signal to the exit, and the files left (``costs.json`` and the runs'
``.mcap.part``: no half report, no worker left running).

    python perf/perf_bench_stop.py [--trials 3]
"""

from __future__ import annotations

import argparse
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def trial(folder: Path) -> tuple[int, float, list[str]]:
    out = folder / "bench"
    proc = subprocess.Popen(
        [sys.executable, "-m", "lockctl", "bench", "--trackers", "mosse,kcf", "--objects", "s",
         "--disturbances", "no", "--duration", "30", "--jobs", "2", "--out", str(out)],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )  # fmt: skip
    part = out / "no-disturb-s-mosse.mcap.part"
    deadline = time.monotonic() + 120
    while not part.exists() and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.01)
    time.sleep(0.5)
    t0 = time.monotonic()
    proc.send_signal(signal.SIGTERM)
    code = proc.wait(timeout=60)
    return code, time.monotonic() - t0, sorted(p.name for p in out.iterdir())


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--trials", type=int, default=3)
    args = p.parse_args()
    for n in range(args.trials):
        with tempfile.TemporaryDirectory() as tmp:
            code, took, left = trial(Path(tmp))
        print(f"trial {n}: exit {code}, {took:.2f} s after SIGTERM, left {left}")


if __name__ == "__main__":
    main()
