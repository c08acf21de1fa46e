"""Production runs end to end: a small fleet does its transport jobs, dispatched by the workcell,
in process on both links and through the real processes (the Task messages pass the router's
access control)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import yaml

import cell.scenario
from cell.scenario import load_scenario, scenario_from_dict, scenario_to_yaml_dict
from deploy.inprocess import run_inprocess
from deploy.summary import RunSummary

_SCENARIOS = Path(cell.scenario.__file__).resolve().parent / "scenarios"  # by path: see test_shared_control
IMPAIRED = {"latency_ms": 200.0, "jitter_ms": 50.0, "loss": 0.1}


def small_fleet() -> dict:
    """shop_floor_fleet cut down: two robots, three jobs to the nearest machines, the forklift
    and an operator crossing the main aisle."""
    d = scenario_to_yaml_dict(load_scenario(_SCENARIOS / "shop_floor_fleet.yaml"))
    d["name"], d["duration"] = "small_fleet", 300
    d["robots"] = d["robots"][:2]
    d.pop("jobs")
    d["jobs"] = [{"id": "j1", "from": "setup_a", "to": "m5_port", "release": 0, "deadline": 60, "load_s": 2, "unload_s": 2},
                 {"id": "j2", "from": "setup_b", "to": "m1_port", "release": 0, "deadline": 70, "load_s": 2, "unload_s": 2},
                 {"id": "j3", "from": "setup_a", "to": "m2_port", "release": 5, "deadline": 20, "load_s": 2, "unload_s": 2}]
    keep = {"forklift1"}
    d["obstacles"] = [o for o in d["obstacles"] if o["id"] in keep]
    return d


def _check(s: RunSummary, label: str) -> None:
    assert not s.collisions, f"{label}: {s.collisions[:1]}"
    assert s.outcome == "reached", f"{label}: {s.outcome}"
    p = s.production
    assert p is not None and (p.completed, p.total) == (3, 3), label
    assert p.late >= 1 and next(j for j in p.jobs if j.id == "j3").late  # j3's deadline is out of reach
    for j in p.jobs:  # the legs in order, each robot's jobs one after the other
        assert j.t_start_s <= j.t_load_start_s < j.t_loaded_s <= j.t_unload_start_s < j.t_delivered_s, j
        assert j.t_loaded_s - j.t_load_start_s == pytest.approx(2.0) and j.robot_id in ("amr1", "amr2")
    assert {j.robot_id for j in p.jobs} == {"amr1", "amr2"}  # both robots work
    assert 0 < p.throughput_ratio < 1 and p.makespan_s == s.sim_time_s
    assert [a["job"] for a in s.dispatch["assignments"]][:2] == ["j1", "j2"]  # earliest deadlines first


def test_a_small_fleet_delivers_every_job_over_the_impaired_link() -> None:
    # (the clean link: through the processes, below; the in-process runner gives the same run)
    s = run_inprocess(scenario_from_dict(small_fleet(), "small_fleet.yaml"), **IMPAIRED).summary
    _check(s, "impaired")


@pytest.mark.timeout(180)
def test_a_small_fleet_through_the_processes(procs, tmp_path) -> None:
    path = tmp_path / "small_fleet.yaml"
    path.write_text(yaml.safe_dump(small_fleet(), sort_keys=False))
    out = tmp_path / "run"
    p = procs.start("-m", "deploy", "run", str(path), "--out", str(out), "--no-map")
    text, _ = p.communicate(timeout=170)
    assert p.returncode == 0, text
    s = RunSummary.model_validate(json.loads((out / "summary.json").read_text()))
    _check(s, "processes")
    assert "jobs: 3/3 delivered" in text
    agents = [json.loads((out / f"agent-amr{i}.json").read_text()) for i in (1, 2)]
    assert sum(a["legs_done"] for a in agents) >= 6 and all(a["tasks_applied"] >= 2 for a in agents)
