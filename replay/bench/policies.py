"""``rovlock bench --policies stop,trust``: every cell under each lost-track policy
(lockctl.core.lost_policy), each policy's bench in ``DIR/policy-P/`` (its recordings,
tables and detector.csv), and side by side in ``DIR/policies.csv`` and
``DIR/policies.md``: per experiment x tracker x policy the runs, the system and tracker
verdicts (replay.verdict), the stops, the median success AUC and AO, and the median true
displacement.
"""

from __future__ import annotations

import argparse
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pandas as pd

from replay.errors import ReplayError
from replay.options import sweep

POLICY_COLUMNS = (
    "experiment",
    "tracker",
    "policy",
    "runs",
    "system_fails",
    "tracker_fails",
    "stops",
    "false_stops",
    "success_auc",
    "ao",
    "true_position_error_m",
)


def parse_policies(text: str) -> list[str]:
    from lockctl.core.lost_policy import POLICIES

    names = [p.strip() for p in str(text).split(",") if p.strip()]
    bad = [p for p in names if p not in POLICIES]
    if not names or bad:
        msg = f"--policies {text!r}: give some of {', '.join(POLICIES)}, comma-separated"
        raise ReplayError(msg)
    if len(set(names)) != len(names):
        msg = f"--policies {text!r}: a policy is given twice"
        raise ReplayError(msg)
    return names


def folder(out: Path, policy: str) -> Path:
    return out / f"policy-{policy}"


def run_policies(args: argparse.Namespace, run_one: Callable[[argparse.Namespace], int]) -> int:
    """The bench once per policy (``run_one`` is ``rovlock bench``'s own run), then the
    side-by-side table; the worst exit status of the runs."""
    policies = parse_policies(args.policies)
    out = Path(args.out)
    status = sweep(
        args, run_one, option="policies", attr="policy", values=policies, folder=folder, say=True
    )
    table = policy_table(out, policies)
    out.mkdir(parents=True, exist_ok=True)
    table.to_csv(out / "policies.csv", index=False, float_format="%.6g")
    text = policy_markdown(table)
    (out / "policies.md").write_text(text, encoding="utf-8")
    print(f"\n{text}\npolicies: {out / 'policies.csv'}, {out / 'policies.md'}")
    return status


def policy_table(out: Path, policies: list[str]) -> pd.DataFrame:
    rows: list[dict[str, Any]] = []
    for policy in policies:
        path = folder(out, policy) / "summary.csv"
        if not path.is_file():
            continue  # every run of it failed to run: its errors were printed
        summary = pd.read_csv(path)
        for (exp, trk), g in summary.groupby(["experiment", "tracker"], sort=False):
            rows.append(
                {
                    "experiment": exp,
                    "tracker": trk,
                    "policy": policy,
                    "runs": len(g),
                    "system_fails": int(g["fail"].astype(bool).sum()),
                    "tracker_fails": int(g["tracker_fail"].fillna(False).astype(bool).sum()),
                    "stops": int(g["stopped"].fillna(False).astype(bool).sum()),
                    "false_stops": int((g["stop_class"].astype(str) == "false").sum()),
                    "success_auc": float(pd.to_numeric(g["success_auc"]).median()),
                    "ao": float(pd.to_numeric(g["ao"]).median()),
                    "true_position_error_m": float(
                        pd.to_numeric(g["true_position_error_m"]).median()
                    ),
                }
            )
    return pd.DataFrame(rows, columns=list(POLICY_COLUMNS))


def policy_markdown(table: pd.DataFrame) -> str:
    lines = [
        "Lost-track policies side by side (lockctl/core/lost_policy.py; verdicts from the",
        "truth, replay/verdict.py): system / tracker FAILs of the runs, stops (false ones),",
        "median success AUC and GOT-10k AO, median true displacement.",
        "",
        "| experiment | tracker | policy | FAIL system | FAIL tracker | stops (false) | AUC | AO "
        "| displacement (m) |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for r in table.itertuples(index=False):
        lines.append(
            f"| {r.experiment} | {r.tracker} | {r.policy} | {r.system_fails}/{r.runs} | "
            f"{r.tracker_fails}/{r.runs} | {r.stops} ({r.false_stops}) | {r.success_auc:.3f} "
            f"| {r.ao:.3f} | {r.true_position_error_m:.3f} |"
        )
    return "\n".join(lines) + "\n"
