"""The report rendered from a small hand-made results.csv: tables, verdicts, embedded plots."""

from __future__ import annotations

import csv

import pytest

from deploy.cli import main as deploy_main
from deploy.report import write_report
from deploy.results import (
    DERIVED_COLUMNS,
    PARAM_COLUMNS,
    flatten,
    read_results,
    to_runs,
    write_results,
)
from deploy.stats import Z95, link_key, mcnemar_p, mean_ci_half, paired, quantile, rate_pct, wilson
from deploy.sweep_plots import PLOTS, write_plots


def row(variant: str, scenario: str, outcome: str, latency: float | None = None, loss: float | None = None,
        ratio: float | None = None, clearance: float = 0.5) -> dict:
    return {"run_id": f"{scenario}-{variant}-{latency}-{loss}", "variant": variant, "scenario": scenario, "seed": 0,
            "latency_ms": latency, "loss": loss, "link_used": latency is not None, "outcome": outcome,
            "time_ratio": ratio if outcome == "reached" else None, "min_clearance_m": clearance,
            "link.uplink.sent": 10}


def results(tmp_path) -> list[dict]:
    rows = []
    for i in range(10):  # the paper: 9 of 10 reached at 0 ms, 5 of 10 at 400 ms
        rows.append(row("fuzzy+workcell", f"s{i}", "reached" if i < 9 else "collision", 0.0, 0.0, 1.2, 0.6))
        rows.append(row("fuzzy+workcell", f"s{i}", "reached" if i < 5 else "collision", 400.0, 0.0, 1.5, 0.1))
        # the agent alone collides in 8 of 10, on s0..s7 (where the paper at 0 ms got through)
        rows.append(row("fuzzy", f"s{i}", "collision" if i < 8 else "reached", ratio=1.0, clearance=0.0))
    write_results(rows, tmp_path / "results.csv")
    return rows


def test_wilson_and_mcnemar_known_values() -> None:
    lo, hi = wilson(9, 10)
    assert lo == pytest.approx(0.5958, abs=1e-4) and hi == pytest.approx(0.9821, abs=1e-4)
    assert wilson(0, 5)[0] == 0.0 and wilson(5, 5)[1] == 1.0
    assert mcnemar_p(0, 8) == pytest.approx(2 / 2**8)
    assert mcnemar_p(3, 3) == 1.0 and mcnemar_p(0, 0) == 1.0


def test_report_tables_verdicts_and_plots(tmp_path) -> None:
    results(tmp_path)
    path = write_report(tmp_path, title="Small")
    text = path.read_text()
    assert text.startswith("# Small")
    assert "| fuzzy+workcell | 0 | 0 | 10 | 90.0 (60-98) | 10.0 (2-40) | 0 | 0 | 1.200 / 1.200 | 0.60 / 0.60 |" in text
    assert "| fuzzy+workcell | 400 | 0 | 10 | 50.0 (24-76) | 50.0 (24-76) |" in text
    assert "| fuzzy | no link | - | 10 | 20.0 (6-51) | 80.0 (49-94) |" in text
    # at 0 ms the paper collides alone once (s9), the agent alone 8 times: significant (p = 0.039)
    line = next(s for s in text.splitlines() if "fuzzy+workcell vs fuzzy** at 0 ms" in s)
    assert "**lower** collision rate (10.0 % vs 80.0 %" in line and "p = 0.039" in line
    line = next(s for s in text.splitlines() if "fuzzy+workcell vs fuzzy** at 400 ms" in s)
    assert "no clear difference in collisions" in line
    for p in PLOTS:
        assert f"]({p})" in text and (tmp_path / p).stat().st_size > 5_000


def test_pairs_only_match_the_same_scenario_and_seed(tmp_path) -> None:
    results(tmp_path)
    runs = read_results(tmp_path / "results.csv")
    (p0, p400) = paired(runs, "fuzzy+workcell", "fuzzy")
    assert p0.link == (0.0, 0.0) and p0.pairs == 10
    assert (p0.only_a_collided, p0.only_b_collided) == (1, 8)
    assert (p400.only_a_collided, p400.only_b_collided) == (2, 5)
    assert p0.time_ratio_diff == pytest.approx(0.2)  # s8: 1.2 vs 1.0


def test_report_cli_needs_results(tmp_path, capsys) -> None:
    assert deploy_main(["report", str(tmp_path)]) == 2
    assert "results.csv" in capsys.readouterr().err


def test_a_single_latency_draws_bars_per_planner(tmp_path) -> None:
    rows = [r for r in results(tmp_path) if r["latency_ms"] in (None, 0.0)]
    paths = write_plots(rows, tmp_path / "bars")
    assert [p.name for p in paths] == list(PLOTS) and all(p.stat().st_size > 5_000 for p in paths)


def test_stats_helpers_known_values() -> None:
    assert quantile([], 0.5) is None
    assert quantile([3.0, 1.0, 2.0, 4.0], 0.5) == pytest.approx(2.5)
    assert quantile([0.0, 10.0], 0.05) == pytest.approx(0.5)
    assert mean_ci_half([1.0]) == 0.0
    assert mean_ci_half([1.0, 3.0]) == pytest.approx(Z95)  # stdev sqrt(2) over sqrt(2) runs
    runs = to_runs([row("fuzzy", f"s{i}", "reached" if i < 9 else "collision", ratio=1.0) for i in range(10)])
    y, below, above = rate_pct(runs, "reached")  # 9 of 10: Wilson 59.58 % .. 98.21 %
    assert (y, below, above) == pytest.approx((90.0, 30.42, 8.21), abs=0.01)
    assert sorted([(400.0, 0.0), None, (0.0, 0.1)], key=link_key) == [None, (0.0, 0.1), (400.0, 0.0)]


def test_results_csv_round_trip(tmp_path) -> None:
    assert flatten({"a": {"b": 1, "c": [1, 2]}, "d": None}) == {"a.b": 1, "a.c": "[1, 2]", "d": None}
    rows = results(tmp_path)
    with open(tmp_path / "results.csv", newline="") as f:
        header = next(csv.reader(f))
    assert header[:len(PARAM_COLUMNS) + len(DERIVED_COLUMNS)] == [*PARAM_COLUMNS, *DERIVED_COLUMNS]
    runs = read_results(tmp_path / "results.csv")
    assert runs == to_runs(rows)  # the strings of the file read back as the values that were written
    assert {r.link for r in runs if r.variant == "fuzzy"} == {None}
