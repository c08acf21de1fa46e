"""Routes through layouts: hand-computed lengths, detours, dead ends, clearance on random layouts."""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely
from shapely.geometry import LineString, Point

from cell.routing import (
    NODE_OFFSET_M,
    Layout,
    NoRouteError,
    plan_route,
    shortest_route_length,
)
from cell.scenario import load_scenario, scenario_from_dict

RADIUS_M = 0.3  # [m]
MARGIN_M = 0.2  # [m]
CLEAR_M = RADIUS_M + MARGIN_M


def _clearance(layout: Layout, waypoints: np.ndarray) -> float:
    """Least distance [m] from any route segment to any wall or machine."""
    return min(layout.obstacles.distance(LineString(waypoints[k:k + 2])) for k in range(len(waypoints) - 1))


def _box(x0: float, y0: float, x1: float, y1: float) -> list[tuple[float, float]]:
    return [(x0, y0), (x1, y0), (x1, y1), (x0, y1)]


def test_open_floor_is_the_straight_segment() -> None:
    route = plan_route(Layout.from_geometry(), (0.0, 0.0), (3.0, 4.0), RADIUS_M)
    assert np.array_equal(route.waypoints, [[0.0, 0.0], [3.0, 4.0]])
    assert route.length_m == 5.0 and route.waypoints.dtype == np.float64


def test_wall_is_passed_round_its_end() -> None:
    layout = Layout.from_geometry(walls=[[(0.0, -5.0), (0.0, 1.0)]])
    route = plan_route(layout, (-3.0, 0.0), (3.0, 0.0), RADIUS_M, MARGIN_M)
    # round the square end cap: its corners (+-c, 1 + c), c = radius + margin + node offset
    c = CLEAR_M + NODE_OFFSET_M
    assert np.allclose(route.waypoints, [[-3.0, 0.0], [-c, 1.0 + c], [c, 1.0 + c], [3.0, 0.0]])
    assert route.length_m == pytest.approx(2.0 * math.hypot(3.0 - c, 1.0 + c) + 2.0 * c, abs=1e-9)
    assert route.margin_m == MARGIN_M


def test_u_of_machines_is_entered_from_its_open_side() -> None:
    # bottom block and two arms: a U open toward +y; the goal sits inside, by the bottom block
    layout = Layout.from_geometry(machines=[_box(0, 0, 6, 1), _box(0, 1, 1, 5), _box(5, 1, 6, 5)])
    route = plan_route(layout, (3.0, -2.0), (3.0, 1.6), RADIUS_M, MARGIN_M)
    assert route.waypoints[:, 1].max() > 5.0 + CLEAR_M  # over the arms' ends
    assert route.length_m >= (5.5 + 2.0) + (5.5 - 1.6)  # up past the arm and back down, at least
    assert _clearance(layout, route.waypoints) >= CLEAR_M


def test_dead_end_aisle_is_left_the_way_it_came() -> None:
    aisle = [(0.0, 1.0), (6.0, 1.0), (6.0, -1.0), (0.0, -1.0)]  # closed at x = 6, open at x = 0
    layout = Layout.from_geometry(walls=[aisle])
    route = plan_route(layout, (5.0, 0.0), (8.0, 0.0), RADIUS_M, MARGIN_M)
    # out of the mouth past the inner corner of the upper wall's end, round its outer corner,
    # along its outer side and down to the goal (corners at c = radius + margin + node offset)
    c = CLEAR_M + NODE_OFFSET_M
    corners = [[-c, 1.0 - c], [-c, 1.0 + c], [6.0 + c, 1.0 + c]]
    upper = route.waypoints * [1.0, np.sign(route.waypoints[1, 1])]  # or the mirror, round the lower
    assert np.allclose(upper, [[5.0, 0.0], *corners, [8.0, 0.0]])
    assert route.length_m == pytest.approx(math.hypot(5.0 + c, 1.0 - c) + 2.0 * c + 6.0 + 2.0 * c
                                           + math.hypot(2.0 - c, 1.0 + c), abs=1e-9)
    assert _clearance(layout, route.waypoints) >= CLEAR_M


def test_station_inside_the_margin_is_reached_by_a_connector() -> None:
    layout = Layout.from_geometry(machines=[_box(0, 0, 2, 2)])
    goal = (2.4, 1.0)  # a load port 0.4 m from the face; radius + margin is 0.55 m
    route = plan_route(layout, (6.0, 1.0), goal, 0.35, 0.2)
    assert route.margin_m == 0.2
    assert np.allclose(route.waypoints, [[6.0, 1.0], [2.55 + NODE_OFFSET_M, 1.0], goal])
    assert _clearance(layout, route.waypoints) == pytest.approx(0.4)


def test_a_gap_that_keeps_half_the_margin_beats_a_nearer_one_that_keeps_none() -> None:
    room = [*_box(-5, -5, 5, 5), (-5.0, -5.0)]
    # a 0.7 m gap on the straight line (the robot fits with margin 0) and a 0.9 m one 1.45 m up
    # (it fits with half the margin, 0.1 m, not the whole)
    divider = [[(0.0, -5.0), (0.0, -0.35)], [(0.0, 0.35), (0.0, 1.0)], [(0.0, 1.9), (0.0, 5.0)]]
    layout = Layout.from_geometry(walls=[room, *divider])
    route = plan_route(layout, (-3.0, 0.0), (3.0, 0.0), RADIUS_M, MARGIN_M)
    assert route.margin_m == pytest.approx(MARGIN_M / 2) and route.length_m > 6.0
    crossing = LineString(route.waypoints).intersection(LineString([(0.0, -5.0), (0.0, 5.0)]))
    assert 1.0 < crossing.y < 1.9  # through the wider gap
    assert _clearance(layout, route.waypoints) >= RADIUS_M + MARGIN_M / 2 - 1e-9


def test_narrow_gap_falls_back_to_margin_zero() -> None:
    room = [*_box(-5, -5, 5, 5), (-5.0, -5.0)]
    divider = [[(0.0, -5.0), (0.0, -0.4)], [(0.0, 0.4), (0.0, 5.0)]]  # a 0.8 m gap at y = 0
    layout = Layout.from_geometry(walls=[room, *divider])
    route = plan_route(layout, (-3.0, 0.0), (3.0, 0.0), RADIUS_M, MARGIN_M)
    assert route.margin_m == 0.0 and route.length_m == pytest.approx(6.0)
    assert _clearance(layout, route.waypoints) >= RADIUS_M


@pytest.mark.parametrize("walls, machines", [
    ([[*_box(10, 10, 12, 12), (10.0, 10.0)]], []),  # a closed 2 m room: the goal has free space
    ([], [_box(9, 9, 13, 10), _box(9, 12, 13, 13), _box(9, 10, 10, 12), _box(12, 10, 13, 12)]),
    ([[*_box(10.5, 10.5, 11.5, 11.5), (10.5, 10.5)]], []),  # 1 m: all of it within the radius
])
def test_enclosed_goal_has_no_route_and_the_error_names_the_ends(walls, machines) -> None:
    layout = Layout.from_geometry(walls, machines)
    with pytest.raises(NoRouteError, match=r"from \(0\.000, 0\.000\) to \(11\.000, 11\.000\)"):
        plan_route(layout, (0.0, 0.0), (11.0, 11.0), RADIUS_M, MARGIN_M)


def test_start_inside_a_machine_has_no_route() -> None:
    layout = Layout.from_geometry(machines=[_box(0, 0, 2, 2)])
    with pytest.raises(NoRouteError):
        plan_route(layout, (1.0, 1.0), (5.0, 5.0), RADIUS_M)


def test_from_scenario_routes_round_the_cup() -> None:
    scenario = load_scenario("u_trap")
    robot = scenario.robots[0]
    layout = Layout.from_scenario(scenario)
    route = plan_route(layout, robot.start, robot.goal, robot.radius_m)
    assert route.length_m > math.dist(robot.start, robot.goal) + 1.0
    assert _clearance(layout, route.waypoints) >= robot.radius_m + route.margin_m


def test_from_scenario_takes_machines_as_polygons() -> None:
    d = {"version": 2, "name": "m", "dt": 0.1, "duration": 10, "goal_tolerance": 0.1,
         "robots": [{"id": "r", "start": [0, 0], "heading": 0, "goal": [4, 0], "max_speed": 1,
                     "max_turn_rate": 90, "radius": 0.3}],
         "machines": [{"id": "M1", "polygon": [[1.5, -1], [2.5, -1], [2.5, 1], [1.5, 1]]}]}
    layout = Layout.from_scenario(scenario_from_dict(d))
    assert layout.machines[0].area == pytest.approx(2.0)
    assert shapely.contains(layout.obstacles, Point(2.0, 0.0))
    with pytest.raises(NoRouteError):  # a start inside the block
        plan_route(layout, (2.0, 0.0), (4.0, 0.0), 0.3)


def _random_layout(rng: np.random.Generator) -> Layout:
    machines = []
    for _ in range(6):
        x, y = rng.uniform(1.0, 10.0, 2)
        w, h = rng.uniform(0.5, 2.0, 2)
        machines.append(_box(x, y, x + w, y + h))
    walls = [[*_box(0, 0, 12, 12), (0.0, 0.0)]]
    for _ in range(4):
        a = rng.uniform(1.0, 11.0, 2)
        walls.append([tuple(a), tuple(a + rng.uniform(-3.0, 3.0, 2))])
    return Layout.from_geometry(walls, machines)


def _free_point(rng: np.random.Generator, layout: Layout) -> tuple[float, float]:
    while True:
        p = rng.uniform(0.5, 11.5, 2)
        if layout.obstacles.distance(Point(p)) > CLEAR_M:
            return float(p[0]), float(p[1])


def test_routes_on_random_layouts_keep_their_clearance() -> None:
    rng = np.random.default_rng(3)
    planned = 0
    for _ in range(12):
        layout = _random_layout(rng)
        start, goal = _free_point(rng, layout), _free_point(rng, layout)
        try:
            route = plan_route(layout, start, goal, RADIUS_M, MARGIN_M)
        except NoRouteError:
            continue
        planned += 1
        assert np.array_equal(route.waypoints[0], start) and np.array_equal(route.waypoints[-1], goal)
        assert _clearance(layout, route.waypoints) >= RADIUS_M + route.margin_m
        assert shortest_route_length(layout, start, goal, RADIUS_M) <= route.length_m + 1e-9
    assert planned >= 8


def test_free_reach_pulls_a_point_back_to_where_the_way_has_room() -> None:
    from cell.routing import free_reach

    wall = Layout.from_geometry(walls=[[(2.0, -3.0), (2.0, 3.0)]])
    assert free_reach(wall, (0.0, 0.0), (0.0, 4.0), 0.3) == (0.0, 4.0)  # parallel to the wall: all free
    x, y = free_reach(wall, (0.0, 0.0), (4.0, 0.0), 0.3)
    assert y == 0.0 and 1.25 <= x <= 1.7  # stops short of the wall by the clearance
    assert free_reach(wall, (1.75, 0.0), (4.0, 0.0), 0.3) is None  # no room even for the first step
    assert free_reach(Layout.from_geometry(), (0.0, 0.0), (4.0, 0.0), 0.3) == (4.0, 0.0)


@pytest.mark.parametrize("cap_m", [0.45, 50.0])
def test_clearance_is_shapelys_distance_below_its_cap(cap_m) -> None:
    rng = np.random.default_rng(11)
    cup = [(4, 4), (8, 4), (8, 8), (7, 8), (7, 5), (5, 5), (5, 8), (4, 8)]  # not convex
    for k in range(8):
        layout = _random_layout(rng) if k else Layout.from_geometry([[(0, 0), (12, 0)]], [cup])
        x, y = rng.uniform(-1.0, 13.0, (2, 40, 30))
        ref = shapely.distance(layout.obstacles, shapely.points(x.ravel(), y.ravel())).reshape(x.shape)
        got = layout.clearance(x, y, cap_m)
        assert got.shape == x.shape
        np.testing.assert_allclose(got, np.minimum(ref, cap_m), rtol=0.0, atol=1e-12)
    # deep inside a machine, far from every edge, and no points at all
    block = Layout.from_geometry([], [_box(0, 0, 10, 10)])
    assert block.clearance(np.array([5.0]), np.array([5.0]), 0.5)[0] == 0.0
    assert Layout.from_geometry().clearance(np.zeros(0), np.zeros(0), 1.0).shape == (0,)
    assert Layout.from_geometry().clearance(np.ones(3), np.ones(3), 1.0).tolist() == [1.0] * 3
