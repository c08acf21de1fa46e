"""The oracle: free-floor time, waiting for a crossing vehicle, a corridor swept by a vehicle
(no way), a blocked start, walls that force a detour, and the shipped scenarios."""

from __future__ import annotations

import math

import pytest

from cell.oracle import oracle, oracle_robot
from cell.scenario import load_scenario, scenario_from_dict


def _scene(obstacles: list[dict] | None = None, walls: list | None = None, goal=(10.0, 0.0),
           duration: float = 60.0, speed: float = 0.5) -> dict:
    return {"version": 1, "name": "t", "dt": 0.1, "duration": duration, "seed": 0, "goal_tolerance": 0.15,
            "robots": [{"id": "amr1", "start": [0.0, 0.0], "heading": 0, "goal": list(goal), "max_speed": speed,
                        "max_turn_rate": 100, "max_accel": 0.5, "radius": 0.25}],
            "obstacles": obstacles or [], "walls": walls or []}


def test_free_floor_takes_distance_over_top_speed() -> None:
    (r,) = oracle(scenario_from_dict(_scene()))
    assert r.way and r.reason == "reached"
    straight = (10.0 - 0.15) / 0.5
    assert straight - 0.2 <= r.t_s <= straight + 0.2  # along an axis the grid is exact to a cell


def test_diagonal_is_at_most_twelve_percent_optimistic() -> None:
    (r,) = oracle(scenario_from_dict(_scene(goal=(8.0, 4.0))))
    true = (math.hypot(8.0, 4.0) - 0.15) / 0.5
    assert true / 1.12 - 0.2 <= r.t_s <= true + 0.2


def test_robot_waits_or_swerves_for_a_crossing_vehicle_and_loses_little() -> None:
    # a wide vehicle crosses the straight path at x = 5 exactly when the robot would be there
    crossing = {"id": "c", "start": [5.0, -6.0], "heading": 90, "speed": 0.6, "radius": 0.6}
    (r,) = oracle(scenario_from_dict(_scene([crossing])))
    assert r.way
    assert r.t_s >= (10.0 - 0.15) / 0.5 - 0.2


def test_a_corridor_swept_wall_to_wall_has_no_way() -> None:
    # a corridor 1.2 m wide, closed behind the robot; a vehicle as wide as the corridor drives in
    walls = [[(-1.0, -0.6), (12.0, -0.6)], [(-1.0, 0.6), (12.0, 0.6)], [(-1.0, -0.6), (-1.0, 0.6)]]
    plug = {"id": "plug", "start": [14.0, 0.0], "heading": 180, "speed": 1.0, "radius": 0.55}
    (r,) = oracle(scenario_from_dict(_scene([plug], walls)))
    assert not r.way and r.reason == "trapped"
    # the robot flees to the closed end (x = -0.75); the plug's disc reaches it at x = 0.05, t = 13.95 s
    assert r.trapped_at_s == pytest.approx(13.95, abs=0.25)


def test_the_same_corridor_without_the_vehicle_is_driven_through() -> None:
    walls = [[(-1.0, -0.6), (12.0, -0.6)], [(-1.0, 0.6), (12.0, 0.6)], [(-1.0, -0.6), (-1.0, 0.6)]]
    (r,) = oracle(scenario_from_dict(_scene(walls=walls)))
    assert r.way


def test_a_wall_across_the_floor_means_no_way() -> None:
    walls = [[(5.0, -50.0), (5.0, 50.0)]]
    (r,) = oracle(scenario_from_dict(_scene(walls=walls, duration=20.0)))
    assert not r.way and r.reason == "too_slow"


def test_a_vehicle_driving_at_the_start_is_stepped_aside_from() -> None:
    s = scenario_from_dict(_scene([{"id": "o", "start": [3.0, 0.0], "heading": 180, "speed": 1.0, "radius": 0.3}]))
    # it reaches the robot's start at t = 2.45 s; a robot that may step aside escapes
    (r,) = oracle(s)
    assert r.way


def test_too_coarse_or_too_large_is_a_clear_error() -> None:
    s = scenario_from_dict(_scene())
    with pytest.raises(ValueError, match="cell_m must be > 0"):
        oracle_robot(s, s.robots[0], cell_m=0.0)
    with pytest.raises(ValueError, match="use a coarser cell"):
        oracle_robot(s, s.robots[0], cell_m=0.002)


@pytest.mark.parametrize("name", ["table1", "shop_floor", "two_robots", "head_on"])
def test_shipped_scenarios_have_a_way_no_faster_than_the_bound_allows(name: str) -> None:
    s = load_scenario(name)
    for r, spec in zip(oracle(s), s.robots, strict=True):
        assert r.way, name
        straight = (math.dist(spec.start, spec.goal) - s.goal_tolerance_m) / spec.max_speed_mps
        assert r.t_s >= straight / 1.12 - r.step_s
