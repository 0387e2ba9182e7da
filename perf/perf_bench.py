"""Bench scaling: one sweep of short closed-loop runs on 1 local worker, 2 local workers
and a Dask cluster of 2 worker processes on this machine.

Usage: python perf/perf_bench.py [--duration S] [--out DIR]   (or perf/run.py --only bench)

The sweep is 12 runs by default (mosse, kcf, medianflow, truth x no, bubble, with on the
structure, seed 0, reference costs). Each configuration runs ``rovlock bench`` as a
subprocess into its own folder; the figure is the bench's own wall time (``wall.json``:
the runs, the report and the index) and the whole command's; the ratios are against the one
worker run measured in the same call. The three table.md / summary.csv must be
byte-identical (checked). Target: at least 1.8x from 1 to 2 workers (with the default
30 s runs on a quiet machine: 2.02x and, in another call, 2.18x local, 1.71x on the Dask
cluster; docs/bench.md, "Scaling").
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

BIN = Path(sys.executable).parent
SWEEP = [
    "--trackers",
    "mosse,kcf,medianflow,truth",
    "--objects",
    "s",
    "--disturbances",
    "no,bubble,with",
]
CONFIGS = {
    "local_1": ["--jobs", "1"],
    "local_2": ["--jobs", "2"],
    "dask_2": ["--engine", "dask", "--jobs", "2"],
}


def _one(name: str, extra: list[str], duration: float, root: Path) -> dict[str, object]:
    out = root / name
    t0 = time.perf_counter()
    res = subprocess.run(
        [
            str(BIN / "rovlock"),
            "bench",
            *SWEEP,
            "--duration",
            f"{duration:g}",
            *extra,
            "--out",
            str(out),
        ],
        capture_output=True,
        text=True,
    )
    total = time.perf_counter() - t0
    if res.returncode != 0:
        msg = f"{name}: rovlock bench exit {res.returncode}: {res.stderr.strip()[-400:]}"
        raise RuntimeError(msg)
    wall = json.loads((out / "wall.json").read_text())
    runs = wall["runs"]
    return {
        "runs": len(runs),
        "bench_wall_s": wall["total_wall_s"],
        "command_wall_s": round(total, 1),
        "sum_run_wall_s": round(sum(r["wall_s"] for r in runs), 1),
        "table": (out / "table.md").read_bytes(),
        "summary": (out / "summary.csv").read_bytes(),
    }


def run(duration: float = 30.0, out: Path | None = None) -> dict[str, object]:
    root = Path(tempfile.mkdtemp(prefix="bench-bench-")) if out is None else out
    try:
        got = {name: _one(name, extra, duration, root) for name, extra in CONFIGS.items()}
    finally:
        if out is None:
            shutil.rmtree(root, ignore_errors=True)
    base = got["local_1"]
    identical = all(
        g["table"] == base["table"] and g["summary"] == base["summary"] for g in got.values()
    )
    figures: dict[str, object] = {
        "duration_s": duration,
        "runs": base["runs"],
        "cpus": os.cpu_count(),
        "load_avg_1min": os.getloadavg()[0],
        "identical_tables": identical,
    }
    for name, g in got.items():
        figures[name] = {k: v for k, v in g.items() if k not in ("table", "summary")}
        if name != "local_1":
            figures[f"speedup_{name}"] = round(
                float(base["bench_wall_s"])  # type: ignore[arg-type]
                / float(g["bench_wall_s"]),
                2,
            )  # type: ignore[arg-type]
    return figures


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=30.0, help="virtual s per run [30]")
    parser.add_argument("--out", type=Path, help="keep the three bench folders here")
    args = parser.parse_args()
    print(json.dumps(run(args.duration, args.out), indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
