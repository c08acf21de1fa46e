"""Closed loop in-process (World + FuzzyPlanner, no middleware, no workcell)."""

from __future__ import annotations

from pathlib import Path

import pytest

import cell.scenario
from cell.scenario import load_scenario as _load_by_path
from cell.scenario import scenario_from_dict
from deploy.tuning.onboard_loop import run_closed_loop
from robot_agent.fuzzy_planner import FuzzyPlanner
from tests.robot_agent.static_scenes import generated_scenes, zigzag

# By path: under pytest, importlib.resources.files("world_sim") resolves to tests/world_sim.
_SCENARIOS = Path(cell.scenario.__file__).resolve().parent / "scenarios"


def load_scenario(name: str):
    return _load_by_path(_SCENARIOS / f"{name}.yaml")


@pytest.fixture(scope="module")
def planner() -> FuzzyPlanner:
    return FuzzyPlanner.from_package()


def _check_reached(scenario, planner) -> None:
    summary, _ = run_closed_loop(scenario, seed=0, planner=planner)
    r = summary["robots"]["amr1"]
    assert not r["collisions"], f"{scenario.name}: collided {r['collisions']}"
    assert r["outcome"] == "reached", f"{scenario.name}: {r['outcome']}"
    assert r["time_to_goal_s"] <= scenario.duration_s


@pytest.mark.parametrize("name", ["u_trap", "corridor_door", "zigzag", "cluttered_room"])
def test_shipped_static_scenarios_reach_goal(name: str, planner: FuzzyPlanner) -> None:
    _check_reached(load_scenario(name), planner)


# Every scene the seeded generator draws (ranges in tests/robot_agent/static_scenes.py), none
# left out: 20 per seed, 5 of each kind. Seeds 0-1 here (40 scenes, about 5 s); an offline run
# of seeds 0-49 (1,000 scenes) reached 999 with no collision (one post room timed out).
GENERATED = {f"s{seed}/{key}": scene for seed in (0, 1)
             for key, scene in generated_scenes(per_kind=5, seed=seed).items()}


@pytest.mark.parametrize("key", sorted(GENERATED))
def test_generated_static_scenes_reach_goal(key: str, planner: FuzzyPlanner) -> None:
    _check_reached(scenario_from_dict(GENERATED[key], key.replace("/", "_")), planner)


def test_table1_without_workcell_runs_to_an_end(planner: FuzzyPlanner) -> None:
    summary, _ = run_closed_loop(load_scenario("table1"), seed=0, planner=planner)
    outcome = summary["robots"]["amr1"]["outcome"]
    assert outcome in ("reached", "collision")
    print(f"table1 without workcell: {outcome}")


def test_same_seed_same_trajectory(planner: FuzzyPlanner) -> None:
    scenario = scenario_from_dict(zigzag(1.4, 2), "zz")
    _, a = run_closed_loop(scenario, seed=5, planner=planner)
    _, b = run_closed_loop(scenario, seed=5, planner=FuzzyPlanner.from_package())
    assert a == b
    _, c = run_closed_loop(scenario, seed=6, planner=planner)
    assert a != c
