"""Shared control in closed loop (paper Sec. III-IV): fuzzy onboard planner + workcell computer.

Runs the real node logic of all three processes in one process (``deploy.inprocess``), on the
shipped moving-obstacle scenarios and on generated ones (``tests/workcell_server/moving_scenes``,
ranges stated there), with a clean link and with an impaired one (200 ms +- 50 ms latency,
10 % loss, both directions).
"""

from __future__ import annotations

from pathlib import Path

import pytest

import cell.scenario
from cell.scenario import load_scenario as _load_by_path
from cell.scenario import scenario_from_dict
from deploy.inprocess import run_inprocess
from deploy.summary import RunSummary
from tests.workcell_server.moving_scenes import moving_scenes

# By path: under pytest, importlib.resources.files("world_sim") resolves to tests/world_sim.
_SCENARIOS = Path(cell.scenario.__file__).resolve().parent / "scenarios"
IMPAIRED = {"latency_ms": 200.0, "jitter_ms": 50.0, "loss": 0.1}
# The goal is 1.15 (the paper: the robot kept its max speed). With C_t = 5.5 s and a 0.2 s
# subgoal turn lead (workcell.yaml sweep) table1 takes 26.3 s = 1.143 x the 23 s lower bound.
TABLE1_RATIO_MAX = 1.15
SHIPPED_MOVING = ("head_on", "crossing", "crossing_both_sides", "patrol_corridor", "two_robots")
SEEDS = (0, 1, 2, 3, 4)
GENERATED = moving_scenes(per_kind=4, seed=0)
GENERATED_SEEDS = (0,)  # seeds 1-4 pass too (the C_t sweep in workcell.yaml); kept short here


def load_scenario(name: str):
    return _load_by_path(_SCENARIOS / f"{name}.yaml")


def _check_safe_arrival(summary: RunSummary, label: str) -> None:
    assert not summary.collisions, f"{label}: collided {summary.collisions[:1]}"
    assert summary.outcome == "reached", f"{label}: {summary.outcome}"


def test_table1_shared_control_reaches_goal_at_speed() -> None:
    # the paper's own search reproduces its Table I
    s = run_inprocess(load_scenario("table1"), planner="fuzzy", workcell=True, seed=0, workcell_strategy="paper").summary
    _check_safe_arrival(s, "table1")
    assert s.interventions >= 1
    assert s.time_ratio <= TABLE1_RATIO_MAX, s.time_to_goal_s


@pytest.mark.parametrize("seed", SEEDS)
def test_table1_shared_control_over_impaired_link(seed: int) -> None:
    s = run_inprocess(load_scenario("table1"), workcell=True, seed=seed, **IMPAIRED).summary
    _check_safe_arrival(s, f"table1 seed {seed} impaired")
    assert s.interventions >= 1


@pytest.mark.parametrize("impaired", [False, True], ids=["clean", "impaired"])
@pytest.mark.parametrize("name", SHIPPED_MOVING)
def test_shipped_moving_scenarios(name: str, impaired: bool) -> None:
    scenario = load_scenario(name)
    for seed in SEEDS:
        s = run_inprocess(scenario, workcell=True, seed=seed, **(IMPAIRED if impaired else {})).summary
        _check_safe_arrival(s, f"{name} seed {seed}{' impaired' if impaired else ''}")


@pytest.mark.parametrize("impaired", [False, True], ids=["clean", "impaired"])
@pytest.mark.parametrize("key", sorted(GENERATED))
def test_generated_moving_scenes(key: str, impaired: bool) -> None:
    scenario = scenario_from_dict(GENERATED[key], key)
    for seed in GENERATED_SEEDS:
        s = run_inprocess(scenario, workcell=True, seed=seed, **(IMPAIRED if impaired else {})).summary
        _check_safe_arrival(s, f"{key} seed {seed}{' impaired' if impaired else ''}")


def test_table1_fuzzy_alone_runs_to_an_end() -> None:
    s = run_inprocess(load_scenario("table1"), planner="fuzzy", workcell=False, seed=0).summary
    assert s.outcome in ("reached", "collision")
    assert s.interventions == 0


def test_shared_control_is_deterministic() -> None:
    scenario = load_scenario("crossing")
    a = run_inprocess(scenario, workcell=True, seed=3, **IMPAIRED).world.trajectory_rows()
    b = run_inprocess(scenario, workcell=True, seed=3, **IMPAIRED).world.trajectory_rows()
    assert a == b


@pytest.mark.parametrize("seed", range(8))
def test_shop_floor_over_impaired_link_past_an_operator_whose_route_is_unknown(seed: int) -> None:
    # the operator shuttles across the robot's aisle and the workcell sees only its track: a
    # constant-velocity prediction let the robot cross behind it as it walked away and be met
    # when it turned back (link seeds 6, 8, 9 and 13 of 0-18 collided); its patrol, learned from
    # the track (workcell_server.patrol), is predicted along
    s = run_inprocess(load_scenario("shop_floor"), workcell=True, seed=seed, **IMPAIRED).summary
    _check_safe_arrival(s, f"shop_floor seed {seed} impaired")


@pytest.mark.parametrize("impaired", [False, True], ids=["clean", "impaired"])
def test_table1_with_the_default_strategy_at_speed(impaired: bool) -> None:
    # the space-time strategy keeps table1 within the paper's 1.15 on both links: the end-state
    # risk counts every vehicle, also those no candidate can reach within the horizon (passing
    # obs1 on the right ran into obs2's way after it: 1.152 clean, 1.161 impaired)
    s = run_inprocess(load_scenario("table1"), workcell=True, seed=0, **(IMPAIRED if impaired else {})).summary
    _check_safe_arrival(s, "table1 default strategy")
    assert s.time_ratio <= TABLE1_RATIO_MAX, s.time_to_goal_s


def test_a_robot_turns_onto_its_goal_instead_of_circling_it() -> None:
    # random 307: the robot came up to its goal 0.31 m abeam at 0.46 m/s and circled it at that
    # radius until the timeout; steering at its goal it drives no faster than it can turn onto it
    from deploy.suites import random_scenario

    s = run_inprocess(scenario_from_dict(random_scenario(307), "random-0307"), workcell=True, seed=0).summary
    _check_safe_arrival(s, "random-0307")


def test_a_person_standing_beside_an_aisle_does_not_close_it() -> None:
    # fms 31: a person of unknown route walks down the robot's aisle and stays 0.4 m from a machine;
    # with its margin widened as a track's that may start off (up to 0.4 m), the 1.6 m aisle beside
    # it looked closed for good and the robot waited there to the timeout. Seen standing, the person
    # is kept clear of by the margin alone
    from deploy.fms_suite import fms_scenario

    s = run_inprocess(scenario_from_dict(fms_scenario(31), "fms-0031"), workcell=True, seed=0).summary
    _check_safe_arrival(s, "fms-0031 seed 0")


@pytest.mark.parametrize("index", [70, 134])
def test_a_robot_squeezed_between_vehicles_in_an_aisle_gets_out_of_their_way(index: int) -> None:
    # over 200 ms / 10 % loss, link seed 0. fms 134: a cart comes up behind the robot in a 1.7 m
    # aisle while a person crosses ahead and stops at the wall; fms 70: a cart comes down behind and
    # a vehicle up ahead, the robot between their lanes. No way kept the full margins, and the best
    # candidate ran ahead of the cart (134) or waited in the vehicle's lane (70) and was hit. With half
    # the margin the escape search finds the wall side, which the robot can turn onto in time
    from deploy.fms_suite import fms_scenario

    s = run_inprocess(scenario_from_dict(fms_scenario(index), f"fms-{index:04d}"), workcell=True, seed=0,
                      **IMPAIRED).summary
    _check_safe_arrival(s, f"fms-{index:04d} seed 0 impaired")
