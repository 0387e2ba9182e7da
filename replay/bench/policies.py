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
    "lost_object",
    "stops",
    "false_stops",
    "success_auc",
    "ao",
    "true_position_error_m",
    "fail_reasons",
)
#: the experiment column of the rows over the whole plan
ALL = "all"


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
    """Per experiment x tracker x policy, then per tracker x policy over every experiment
    (``experiment`` ``all``)."""
    rows: list[dict[str, Any]] = []
    for policy in policies:
        path = folder(out, policy) / "summary.csv"
        if not path.is_file():
            continue  # every run of it failed to run: its errors were printed
        summary = pd.read_csv(path)
        for (exp, trk), g in summary.groupby(["experiment", "tracker"], sort=False):
            rows.append(_row(str(exp), str(trk), policy, g))
        for trk, g in summary.groupby("tracker", sort=False):
            rows.append(_row(ALL, str(trk), policy, g))
    table = pd.DataFrame(rows, columns=list(POLICY_COLUMNS))
    order = {"all": 1}  # the experiments first, then the whole plan
    key = table["experiment"].map(lambda e: order.get(e, 0))
    return table.assign(_k=key).sort_values("_k", kind="stable").drop(columns="_k")


def _row(exp: str, trk: str, policy: str, g: pd.DataFrame) -> dict[str, Any]:
    fails = _flag(g, "fail")
    reasons = g.loc[fails, "fail_reason"].astype(str).value_counts()
    return {
        "experiment": exp,
        "tracker": trk,
        "policy": policy,
        "runs": len(g),
        "system_fails": int(fails.sum()),
        "tracker_fails": int(_flag(g, "tracker_fail").sum()),
        "lost_object": int(_flag(g, "lost_object").sum()) if "lost_object" in g else None,
        "stops": int(_flag(g, "stopped").sum()),
        "false_stops": int((g["stop_class"].astype(str) == "false").sum()),
        "success_auc": float(pd.to_numeric(g["success_auc"]).median()),
        "ao": float(pd.to_numeric(g["ao"]).median()),
        "true_position_error_m": float(pd.to_numeric(g["true_position_error_m"]).median()),
        "fail_reasons": ", ".join(f"{r} {n}" for r, n in sorted(reasons.items(), key=_by_count)),
    }


def _by_count(item: tuple[str, int]) -> tuple[int, str]:
    return (-int(item[1]), item[0])


def _flag(g: pd.DataFrame, col: str) -> pd.Series:
    """A boolean column of a summary (False where absent: a bench made before it)."""
    if col not in g:
        return pd.Series(False, index=g.index)
    return g[col].map(lambda v: str(v).strip().lower() in ("true", "1"))


def policy_markdown(table: pd.DataFrame) -> str:
    lines = [
        "Lost-track policies side by side (lockctl/core/lost_policy.py; verdicts from the",
        "truth, replay/verdict.py): system / tracker FAILs of the runs; lost: the tracker",
        "lost the object (the verdict without the displacement rule, the paper's FAIL as near",
        "as the truth says it); stops (false ones); median success AUC and GOT-10k AO;",
        "median true displacement; the system FAILs by their first reason. `all`: every",
        "experiment of the plan.",
        "",
        "| experiment | tracker | policy | FAIL system | FAIL tracker | lost | stops (false) "
        "| AUC | AO | displacement (m) | FAILs by reason |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in table.itertuples(index=False):
        n_lost: Any = r.lost_object
        lost = "-" if pd.isna(n_lost) else f"{int(n_lost)}/{r.runs}"
        reasons = str(r.fail_reasons or "-")
        lines.append(
            f"| {r.experiment} | {r.tracker} | {r.policy} | {r.system_fails}/{r.runs} | "
            f"{r.tracker_fails}/{r.runs} | {lost} | {r.stops} ({r.false_stops}) | "
            f"{r.success_auc:.3f} | {r.ao:.3f} | {r.true_position_error_m:.3f} | "
            f"{reasons} |"
        )
    return "\n".join(lines) + "\n"
