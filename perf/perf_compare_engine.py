"""The engine's per-frame cost in this tree against another checkout, in one session.

Runs ``perf/perf_engine.py``'s ``run()`` for this tree and for ``--base`` (another
checkout of rovlock, e.g. a ``git worktree`` of the branch before a change) in
alternating subprocesses, ``--rounds`` times each (the same machine, the same load as
far as the machine allows), and prints per tracker the median over the rounds of:

- ``update``: the tracker's own update (ms, median of the frames);
- ``cost``: the per-frame cost, update + added (ms, medians of the frames): what the
  frame-to-command path costs beside the wait for a busy tracker;
- ``added50``: what the engine adds (ms, median);

and the ratio this tree / base of each (1.05 = 5 % slower).

    python perf/perf_compare_engine.py --base /work/wt-base [--rounds 3] [--seconds 4]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parents[1]
CHILD = (
    "import json, sys; sys.path.insert(0, 'perf'); import perf_engine; "
    "print('RESULT ' + json.dumps(perf_engine.run({seconds}, tuple({trackers!r}))))"
)


def _one(tree: Path, seconds: float, trackers: list[str]) -> dict:
    env = {**os.environ, "PYTHONPATH": str(tree)}
    code = CHILD.format(seconds=seconds, trackers=trackers)
    res = subprocess.run(
        [sys.executable, "-c", code], cwd=tree, env=env, capture_output=True, text=True
    )
    line = next((x for x in res.stdout.splitlines() if x.startswith("RESULT ")), None)
    if line is None:
        # e.g. the vehicle drifted out of view after a tracker lost it: said, and retried
        last = res.stderr.strip().splitlines()[-1:] or ["no output"]
        print(f"perf_engine in {tree} failed ({last[0]}); once more", file=sys.stderr)
        return {}
    return json.loads(line[len("RESULT ") :])


def _figures(result: dict) -> dict[str, dict[str, float]]:
    out = {}
    for name, r in result["trackers"].items():
        upd = r["update_ms_median"] or 0.0
        out[name] = {"update": upd, "cost": upd + r["added_ms_p50"], "added50": r["added_ms_p50"]}
    return out


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--base", type=Path, required=True, help="the other checkout")
    p.add_argument("--rounds", type=int, default=2)
    p.add_argument("--seconds", type=float, default=4.0)
    p.add_argument("--trackers", default="mosse,medianflow,kcf,tld,mil,csrt,boosting,truth")
    args = p.parse_args(argv)
    trackers = [t for t in args.trackers.split(",") if t]
    runs: dict[str, list[dict]] = {"this": [], "base": []}
    loads = []
    for i in range(args.rounds):
        for label, tree in (
            (("base", args.base), ("this", HERE))
            if i % 2 == 0
            else (
                ("this", HERE),
                ("base", args.base),
            )
        ):
            res = _one(tree, args.seconds, trackers) or _one(tree, args.seconds, trackers)
            if not res:
                raise SystemExit(f"perf_engine in {tree} failed twice")
            loads.append(res["load_average_1min"])
            runs[label].append(_figures(res))
            print(f"round {i + 1} {label}: load {res['load_average_1min']}", file=sys.stderr)
    print(f"{'tracker':11s} {'update':>15s} {'cost':>15s} {'added50':>15s}   (this/base, ratio)")
    table = {}
    for name in trackers:
        row = {}
        for key in ("update", "cost", "added50"):
            this = statistics.median(r[name][key] for r in runs["this"])
            base = statistics.median(r[name][key] for r in runs["base"])
            row[key] = (this, base, this / base if base else float("nan"))
        table[name] = row
        cells = " ".join(f"{t:5.2f}/{b:5.2f} {q:4.2f}" for t, b, q in row.values())
        print(f"{name:11s} {cells}")
    print(
        json.dumps(
            {
                "rounds": args.rounds,
                "load_averages": loads,
                "ratios": {
                    n: {k: round(v[2], 3) for k, v in row.items()} for n, row in table.items()
                },
            }
        )
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
