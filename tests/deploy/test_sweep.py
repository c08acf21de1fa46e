"""The sweep: a 2 x 2 grid through the real processes, resumable, one row per run, failures kept."""

from __future__ import annotations

import csv
import sys
from pathlib import Path

import pytest
import yaml

from deploy.cli import main as deploy_main
from deploy.jobs import Job, parse_floats, parse_variant, plan_jobs
from deploy.results import collect_rows
from deploy.runner import JobRunner
from deploy.sweep import sweep

pytestmark = pytest.mark.timeout(120)

SHORT = {  # 2 m north past one obstacle crossing from the right: ~60 ticks
    "version": 1, "name": "short", "dt": 0.1, "duration": 15, "seed": 0, "goal_tolerance": 0.15,
    "robots": [{"id": "amr1", "start": [0.0, 0.0], "heading": 90, "goal": [0.0, 2.0], "max_speed": 0.4,
                "max_turn_rate": 100, "max_accel": 0.5, "radius": 0.25}],
    "obstacles": [{"id": "obs1", "start": [2.0, 1.2], "heading": 180, "speed": 0.3, "radius": 0.25}],
    "walls": [],
}


def write_short_scenario(folder: Path) -> Path:
    path = folder / "short.yaml"
    path.write_text(yaml.safe_dump(SHORT))
    return path


def test_variants_and_plan() -> None:
    assert parse_variant("fuzzy+workcell").strategy == "paper"
    assert parse_variant("fuzzy+vo").strategy == "vo"
    assert parse_variant("direct").strategy is None and not parse_variant("direct").uses_link
    with pytest.raises(ValueError, match="planner variant"):
        parse_variant("fuzzy+orca")
    with pytest.raises(ValueError, match="--loss"):
        parse_floats("0,x", "--loss")
    targets = [("a", "a", 10.0), ("b", "b", 10.0)]
    jobs = plan_jobs(targets, [parse_variant("fuzzy"), parse_variant("fuzzy+workcell")], [0, 200], [0, 0.1], range(2))
    # the agent alone uses no link: once per scenario and seed; the paper: every link setting
    assert len(jobs) == 2 * 2 + 2 * (2 * 2 * 2)
    assert len({j.run_id for j in jobs}) == len(jobs)
    assert "a__fuzzy+workcell__lat200_loss0.1__s1" in {j.run_id for j in jobs}
    fleets = plan_jobs(targets[:1], [parse_variant("fuzzy+spacetime")], [0], [0], range(1), fleets=[1, 4])
    assert [(j.run_id, j.params()["fleet"]) for j in fleets] == [("a__fuzzy+spacetime__lat0_loss0__s0__f1", 1),
                                                                 ("a__fuzzy+spacetime__lat0_loss0__s0__f4", 4)]
    assert "--fleet" in fleets[1].argv(Path("o"), None, False) and "--fleet" not in jobs[0].argv(Path("o"), None, False)


def test_the_production_plot_draws_throughput_against_fleet_size(tmp_path) -> None:
    from deploy.fleet_plot import fleet_size, write_fleet_plot

    rows = [{"variant": "fuzzy+spacetime", "latency_ms": lat, "loss": 0.0, "fleet": n, "collided": False,
             "production.total": 6, "production.completed": 6 if n < 4 else 5, "production.throughput_per_h": 40.0 * n,
             "production.throughput_bound_per_h": 50.0 * n, "production.lateness_mean_s": 30.0 / n}
            for n in (1, 2, 4) for lat in (0.0, 200.0)]
    path = write_fleet_plot(rows, tmp_path / "production.png")
    assert path.stat().st_size > 10_000
    assert fleet_size({"fleet": "", "production.robots.amr1.delivered": 2, "production.robots.amr2.delivered": 1}) == 2


def test_two_by_two_sweep_completes_and_resumes(tmp_path) -> None:
    scenario = write_short_scenario(tmp_path)
    out = tmp_path / "sweep"
    args = (str(scenario), out, [parse_variant("direct+workcell")], [0.0, 300.0], [0.0, 0.5], 1)
    first = sweep(*args, jobs=2, progress=False)
    assert first.planned == 4 and first.skipped == 0 and sum(first.outcomes.values()) == 4
    with open(out / "results.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert sorted((r["latency_ms"], r["loss"]) for r in rows) == [("0.0", "0.0"), ("0.0", "0.5"), ("300.0", "0.0"),
                                                                  ("300.0", "0.5")]
    for r in rows:  # parameters and the flattened summary side by side
        assert r["outcome"] in ("reached", "collision", "timeout") and r["variant"] == "direct+workcell"
        assert float(r["link.latency_ms"]) == float(r["latency_ms"]) and r["workcell_strategy"] == "paper"
        assert int(r["link.uplink.sent"]) > 0 and r["robots.amr1.outcome"] == r["outcome"]
    lossy = next(r for r in rows if r["loss"] == "0.5" and r["latency_ms"] == "0.0")
    assert int(lossy["link.uplink.dropped"]) > 0  # the impairment reached the processes
    assert all((out / p).is_file() for p in ("rates_vs_latency.png", "time_ratio_vs_latency.png", "clearance.png"))

    again = sweep(*args, jobs=2, progress=False)  # everything is there: nothing runs
    assert again.skipped == 4 and sum(again.outcomes.values()) == 0
    victim = next((out / "runs").glob("*lat300_loss0.5*"))
    (victim / "summary.json").unlink()
    third = sweep(*args, jobs=2, progress=False)  # only the missing run is redone
    assert third.skipped == 3 and sum(third.outcomes.values()) == 1
    assert len(collect_rows(out)) == 4


@pytest.mark.parametrize("prefork", ["1", "0"])  # the run forked from the fork server, or an interpreter of its own
def test_a_failed_run_keeps_a_row(tmp_path, monkeypatch, prefork) -> None:
    monkeypatch.setenv("FMS_PREFORK", prefork)
    job = Job("short", "short", parse_variant("fuzzy+workcell"), 0.0, 0.0, 0, 10.0)
    monkeypatch.setattr(Job, "argv", lambda self, out, record, maps: [sys.executable, "-m", "deploy", "run", "--bad"])
    assert JobRunner(tmp_path / "runs", None, False).run(job) == "failed"
    (row,) = collect_rows(tmp_path)
    assert row["outcome"] == "failed" and "exited with code 2" in row["failure"]
    assert "deploy run: error: the following arguments are required: scenario" in row["failure"]
    assert row["run_id"] == job.run_id and not row["reached"]


def test_a_stopped_runner_starts_nothing(tmp_path, monkeypatch) -> None:
    job = Job("short", "short", parse_variant("fuzzy"), None, None, 0, 10.0)
    monkeypatch.setattr(Job, "argv", lambda self, out, record, maps: [sys.executable, "-c", "raise SystemExit(5)"])
    runner = JobRunner(tmp_path / "runs", None, False)
    runner.stop()
    assert runner.run(job) == "skipped"
    assert (tmp_path / "runs" / job.run_id / "params.json").is_file()
    assert not (tmp_path / "runs" / job.run_id / "summary.json").exists() and collect_rows(tmp_path) == []


def test_bad_flags_are_usage_errors(tmp_path, capsys) -> None:
    assert deploy_main(["sweep", "table1", "--latency-ms", "fast", "--out", str(tmp_path)]) == 2
    assert "--latency-ms" in capsys.readouterr().err
    assert deploy_main(["sweep", "nosuch", "--out", str(tmp_path)]) == 2
    assert deploy_main(["sweep", "table1", "--planners", "fuzzy+x", "--out", str(tmp_path)]) == 2
    assert deploy_main(["sweep", "table1", "--fleet", "2.5", "--out", str(tmp_path)]) == 2
    assert "--fleet: expected whole numbers" in capsys.readouterr().err
    assert not (tmp_path / "runs").exists()


def test_run_out_where_nothing_can_be_written_is_a_usage_error(capsys) -> None:
    assert deploy_main(["run", "table1", "--out", "/proc/fms-nope"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["deploy run: --out /proc/fms-nope: cannot write there (No such file or directory)"]


@pytest.mark.parametrize("command", ["sweep", "run", "replay"])
def test_out_that_is_a_file_is_a_usage_error(command: str, tmp_path, capsys) -> None:
    target = tmp_path / "t1"
    target.write_text("not a folder")
    first = {"sweep": "table1", "run": "table1", "replay": str(tmp_path / "x.mcap")}[command]
    assert deploy_main([command, first, "--out", str(target)]) == 2
    assert f"--out {target}: exists and is not a folder" in capsys.readouterr().err
    assert target.read_text() == "not a folder"
