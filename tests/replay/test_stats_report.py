"""stats.csv, comparisons.csv and ranking.md from constructed summaries: a tracker built
to be better comes out significantly better, two identical trackers tie."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from replay.report import stats as S
from replay.report.ranking import beats, ranking_markdown
from replay.report.results import write_stats
from replay.report.stats_report import cell_stats, comparisons
from replay.report.tables import build_summary

EXPS = ("no-disturb-s", "with-disturb-s")


def _summary(seeds: int, *, closedloop: bool = True) -> pd.DataFrame:
    """truth: small errors, never fails; twin_a and twin_b: the same figures per seed;
    broken: fails every run."""
    rng = np.random.default_rng(1)
    rows = []
    for exp in EXPS:
        for seed in range(seeds):
            base = 20 + 5 * rng.random()
            for trk, err, fail in (
                ("truth", 1 + rng.random(), False),
                ("twin_a", base, False),
                ("twin_b", base, False),
                ("broken", 50.0, True),
            ):
                rec = f"{exp}-{trk}" + (f"-r{seed + 1}" if seed else "") + ".mcap"
                rows.append(
                    {
                        "recording": rec if closedloop else f"{exp}-x-r{seed + 1}.mcap",
                        "experiment": exp,
                        "tracker": trk,
                        "repeat": seed + 1,
                        "pace": "closedloop" if closedloop else "every",
                        "seed": seed if closedloop else None,
                        "fail": fail,
                        "median_position_error_px": err,
                        "median_yaw_error_rad": err / 1000,
                        "true_position_error_m": err / 100 if closedloop else None,
                    }
                )
    return build_summary(rows)


def test_stats_columns_and_values() -> None:
    summary = _summary(3)
    stats = cell_stats(summary)
    for col in ("median_position_error_px", "median_yaw_error_rad", "true_position_error_m"):
        assert {col, f"{col}_ci_low", f"{col}_ci_high"} <= set(stats.columns)
    assert {"runs", "fails", "fail_rate", "fail_rate_ci_low", "fail_rate_ci_high"} <= set(
        stats.columns
    )
    assert stats["experiment"].tolist()[-4:] == ["all"] * 4
    broken = stats[(stats["tracker"] == "broken") & (stats["experiment"] == "all")].iloc[0]
    assert (broken["runs"], broken["fails"], broken["fail_rate"]) == (6, 6, 1.0)
    assert (broken["fail_rate_ci_low"], broken["fail_rate_ci_high"]) == (
        pytest.approx(S.wilson_interval(6, 6).low),
        1.0,
    )
    assert np.isnan(broken["median_position_error_px"])  # over the runs that did not fail
    assert broken["true_position_error_m"] == 0.5  # over every run
    cell = stats[(stats["tracker"] == "truth") & (stats["experiment"] == EXPS[0])].iloc[0]
    values = summary[(summary["tracker"] == "truth") & (summary["experiment"] == EXPS[0])]
    want = S.bootstrap_median_ci(values["median_position_error_px"].to_numpy(float))
    assert (
        cell["median_position_error_px"],
        cell["median_position_error_px_ci_low"],
        cell["median_position_error_px_ci_high"],
    ) == tuple(want)


def test_better_is_significant_and_twins_tie() -> None:
    summary = _summary(6)  # 6 pairs per experiment, 12 over all
    comp = comparisons(summary)
    allc = comp[comp["scope"] == "all"]

    def row(metric: str, a: str, b: str) -> pd.Series:
        sel = allc[(allc["metric"] == metric) & (allc["tracker_a"] == a) & (allc["tracker_b"] == b)]
        return sel.iloc[0]

    pos = row("median_position_error_px", "truth", "twin_a")  # truth is lower on all 12
    assert pos["pairs"] == 12 and pos["p_value"] == 2 / 2**12 and pos["significant"]
    assert pos["better"] == "truth"
    twins = row("median_position_error_px", "twin_a", "twin_b")
    assert twins["pairs"] == 12 and twins["equal"] == 12 and twins["p_value"] == 1.0
    assert not twins["significant"] and twins["better"] == ""
    fails = row("fail", "truth", "broken")  # 12 discordant pairs, all one way
    assert fails["significant"] and fails["better"] == "truth" and fails["test"] == "mcnemar_exact"
    assert row("fail", "twin_a", "twin_b")["p_value"] == 1.0
    # Holm within scope x metric: 6 tracker pairs
    fam = allc[allc["metric"] == "median_position_error_px"]
    assert len(fam) == 6
    assert fam["p_holm"].tolist() == pytest.approx(S.holm(fam["p_value"].tolist()))
    # 6 pairs in one experiment: 2/64 = 0.031 alone, but Holm over 6 comparisons needs
    # p < 0.0083: nothing in one experiment is significant on the error
    one = comp[(comp["scope"] == EXPS[0]) & (comp["metric"] == "median_position_error_px")]
    assert not one["significant"].any()
    won = beats(comp, "all")
    assert won["truth"] == {"twin_a", "twin_b", "broken"}
    assert "twin_b" not in won.get("twin_a", set()) and "twin_a" not in won.get("twin_b", set())


def test_ranking_markdown(tmp_path: Path) -> None:
    summary = _summary(6)
    paths = write_stats(tmp_path, summary)
    assert [p.name for p in paths[:3]] == ["stats.csv", "comparisons.csv", "ranking.md"]
    assert {"all-intervals.png", *(f"{e}-intervals.png" for e in EXPS)} == {
        p.name for p in paths if p.suffix == ".png"
    }
    md = (tmp_path / "ranking.md").read_text()
    assert "same seed" in md and "## All experiments" in md
    lines = md.split("## All experiments")[1].strip().splitlines()
    assert lines[2].startswith("| 1 | truth | 0/12 |")
    twin = [ln for ln in lines if "| twin_a |" in ln][0]
    assert twin.startswith("| 2 | twin_a |") and twin.rstrip(" |").endswith("twin_b")
    assert any(ln.startswith("| 4 | broken | 12/12 |") for ln in lines)
    # 4 trackers, 6 comparisons: 2/2^n < 0.05/6 from n = 8 pairs; 2 experiments: 4 repeats
    flat = " ".join(md.split())
    assert "**8 pairs**" in flat and "at least 4 repeats of each of the 2 experiments" in flat
    assert "Here: 6 repeats: too few for a difference within one experiment." in flat
    again = tmp_path / "again"
    write_stats(again, summary, plots=False)
    for name in ("stats.csv", "comparisons.csv", "ranking.md"):
        assert (again / name).read_bytes() == (tmp_path / name).read_bytes()


def test_replay_pairs_by_recording() -> None:
    summary = _summary(3, closedloop=False)
    comp = comparisons(summary)
    assert "true_position_error_m" not in set(comp["metric"])
    pos = comp[
        (comp["scope"] == "all")
        & (comp["metric"] == "median_position_error_px")
        & (comp["tracker_a"] == "truth")
        & (comp["tracker_b"] == "twin_a")
    ]
    assert pos["pairs"].iloc[0] == 6
    md = ranking_markdown(summary, cell_stats(summary), comp)
    assert "the unit is the recording" in " ".join(md.split())


def test_the_simulator_tables_intervals_are_stats_csvs() -> None:
    """table.md's simulator table and stats.csv give the same interval of the true
    displacement, in each experiment and in the pooled row, which resamples within each
    experiment (the experiments here differ, so pooling them unstratified would not do)."""
    import re

    from replay.bench.report import sim_table

    summary = _summary(5)
    summary["true_position_error_m"] += np.where(summary["experiment"] == EXPS[1], 0.5, 0.0)
    summary["true_yaw_error_rad"] = 0.01
    summary["processed_fps"] = 30.0
    stats = cell_stats(summary)
    lines = sim_table(summary).splitlines()
    rows = {r.split("|")[1].strip(): r for r in lines if r.startswith("| ")}
    header = [c.strip() for c in rows["experiment"].strip("|").split("|")]
    for exp, label in ((EXPS[0], EXPS[0]), (EXPS[1], EXPS[1]), ("all", "**all**")):
        cells = [c.strip() for c in rows[label].strip("|").split("|")]
        for trk in ("truth", "twin_a"):
            text = cells[header.index(trk)]
            found = re.search(r"\[([\d.]+), ([\d.]+)\]", text)
            assert found, text
            low, high = (float(v) for v in found.groups())
            want = stats[(stats["experiment"] == exp) & (stats["tracker"] == trk)].iloc[0]
            assert low == round(want["true_position_error_m_ci_low"], 3), (exp, trk, text)
            assert high == round(want["true_position_error_m_ci_high"], 3), (exp, trk, text)
    pooled = summary[summary["tracker"] == "twin_a"]["true_position_error_m"].to_numpy(float)
    unstratified = S.bootstrap_median_ci(pooled)
    want = stats[(stats["experiment"] == "all") & (stats["tracker"] == "twin_a")].iloc[0]
    assert round(unstratified.low, 3) != round(want["true_position_error_m_ci_low"], 3)
