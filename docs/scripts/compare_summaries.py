"""Which runs two benches (or replays) agree on, column by column.

    python docs/scripts/compare_summaries.py OLD/summary.csv NEW/summary.csv [--tracker T]

Compares the rows of the recordings both summaries have, on the columns both have, the
wall-clock ones left out (they differ between any two runs), and prints how many rows are
identical and which differ and in what.  Used for the README's bench: MOSSE's 30 `stop`
runs re-run after the first-update rule, 27 identical and 3 changed (issue 24).
"""

from __future__ import annotations

import argparse

import pandas as pd

#: wall-clock columns (replay.run_table.timing, the bench's wall figures)
WALL = {"fps", "update_ms_median", "update_ms_mean", "wall_s"}


def _same(a: object, b: object) -> bool:
    return bool((pd.isna(a) and pd.isna(b)) or str(a) == str(b))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("old")
    ap.add_argument("new")
    ap.add_argument("--tracker", help="only this tracker's runs")
    args = ap.parse_args()
    old = pd.read_csv(args.old).set_index("recording")
    new = pd.read_csv(args.new).set_index("recording")
    if args.tracker:
        old, new = old[old["tracker"] == args.tracker], new[new["tracker"] == args.tracker]
    cols = [c for c in old.columns if c in new.columns and c not in WALL]
    both = [r for r in new.index if r in old.index]
    differ = {}
    for rec in both:
        changed = [c for c in cols if not _same(old.at[rec, c], new.at[rec, c])]
        if changed:
            differ[rec] = changed
    print(f"{len(both) - len(differ)} of {len(both)} runs identical in {len(cols)} columns")
    for rec, changed in differ.items():
        print(f"{rec}: {', '.join(changed[:8])}{' ...' if len(changed) > 8 else ''}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
