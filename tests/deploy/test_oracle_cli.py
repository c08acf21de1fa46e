"""``deploy oracle`` on names, suites and a sweep folder, and the report's section against it."""

from __future__ import annotations

import csv

from deploy.cli import main as deploy_main
from deploy.oracle import OracleRow, read_oracle, write_rows
from deploy.report import write_report
from deploy.results import write_results
from tests.deploy.test_report import row


def test_oracle_of_shipped_scenarios_prints_and_writes(tmp_path, capsys) -> None:
    out = tmp_path / "o.csv"
    assert deploy_main(["oracle", "table1,head_on", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "table1: a collision-free way exists" in text and "2 of 2 scenario(s) have a collision-free way" in text
    rows = read_oracle(out)
    assert set(rows) == {"table1", "head_on"} and all(r.way for r in rows.values())
    assert rows["table1"].oracle_time_ratio is not None and 0.85 < rows["table1"].oracle_time_ratio <= 1.0


def test_oracle_of_a_suite(capsys) -> None:
    assert deploy_main(["oracle", "fms-3", "--quiet"]) == 0
    assert "of 3 scenario(s)" in capsys.readouterr().out


def test_bad_targets_and_flags_exit_2_naming_them(tmp_path, capsys) -> None:
    assert deploy_main(["oracle", "no_such_scene"]) == 2
    assert "no_such_scene" in capsys.readouterr().err
    assert deploy_main(["oracle", str(tmp_path)]) == 2
    assert "neither results.csv nor scenario files" in capsys.readouterr().err
    assert deploy_main(["oracle", "table1", "--cell", "0"]) == 2
    assert "--cell" in capsys.readouterr().err
    assert deploy_main(["oracle", "table1", "--out", str(tmp_path / "missing" / "o.csv")]) == 2
    assert "--out" in capsys.readouterr().err


def test_sweep_folder_gets_oracle_csv_and_the_report_splits_collisions(tmp_path, capsys) -> None:
    rows = [row("fuzzy+workcell", "table1", "collision", 0.0, 0.0),
            row("fuzzy+workcell", "head_on", "reached", 0.0, 0.0, ratio=1.3),
            row("fuzzy", "table1", "collision"), row("fuzzy", "head_on", "collision")]
    write_results(rows, tmp_path / "results.csv")
    assert deploy_main(["oracle", str(tmp_path), "--quiet"]) == 0
    assert (tmp_path / "oracle.csv").is_file()
    # pretend head_on had no way, to see both columns filled
    oracle = read_oracle(tmp_path / "oracle.csv")
    h = oracle["head_on"]
    write_rows([oracle["table1"], OracleRow("head_on", False, None, h.lower_bound_s, "trapped", 9.0, h.cell_m, 0.0)],
               tmp_path / "oracle.csv")
    text = write_report(tmp_path).read_text()
    assert "## Against the oracle" in text and "1 of 2 scenario(s) have a way; none in head_on" in text
    lines = {ln.split("|")[1].strip(): [c.strip() for c in ln.split("|")[1:-1]]
             for ln in text.split("## Against the oracle")[1].splitlines() if ln.startswith("| fuzzy")}
    assert lines["fuzzy"][3:7] == ["2", "2", "1", "1"]  # runs, collisions, avoidable, unavoidable
    assert lines["fuzzy+workcell"][3:7] == ["2", "1", "1", "0"]


def test_report_without_oracle_has_no_such_section(tmp_path) -> None:
    write_results([row("fuzzy", "table1", "reached", ratio=1.2)], tmp_path / "results.csv")
    assert "Against the oracle" not in write_report(tmp_path).read_text()
    with open(tmp_path / "results.csv", newline="") as f:
        assert next(csv.DictReader(f))["scenario"] == "table1"
