"""The workcell's route guard: plans, re-sends until held, the stall detector, start-up checks."""

from __future__ import annotations

import math

import pytest

from cell.routing import Layout, NoRouteError
from cell.scenario import ObstacleSpec, load_scenario
from workcell_server.routes import (
    RobotSituation,
    RouteConfig,
    RouteManager,
    check_routes,
    patrol_layout,
)

WALL = Layout.from_geometry(walls=[[(2.0, -3.0), (2.0, 3.0)]])  # a wall across the straight line
GOAL = (4.0, 0.0)


def situation(t: float, x: float, y: float = 0.0, held: int = 0, advised: bool = False) -> RobotSituation:
    return RobotSituation(id="amr1", t_s=t, x=x, y=y, goal=GOAL, radius_m=0.25, max_speed_mps=0.4,
                          route_version=held, advised=advised, done=False)


def test_a_route_round_the_wall_is_sent_until_the_robot_holds_it() -> None:
    rm = RouteManager(WALL)
    plans, detours = rm.update(0.0, [situation(0.0, 0.0)])
    assert len(plans) == 1 and plans[0].version == 1 and len(plans[0].waypoints) > 2 and detours == []
    assert plans[0].waypoints[0] == (0.0, 0.0) and plans[0].waypoints[-1] == GOAL
    assert abs(max(y for _, y in plans[0].waypoints)) > 3.0 or abs(min(y for _, y in plans[0].waypoints)) > 3.0
    again, _ = rm.update(0.1, [situation(0.1, 0.04)])
    assert again == plans  # not held yet: sent again
    held, _ = rm.update(0.2, [situation(0.2, 0.08, held=1)])
    assert held == []


def test_a_straight_route_is_never_sent() -> None:
    plans, _ = RouteManager(Layout.from_geometry()).update(0.0, [situation(0.0, 0.0)])
    assert plans == []


def test_stall_detector_catches_a_dither_and_sends_a_detour() -> None:
    cfg = RouteConfig(window_s=4.0, min_progress_m=0.4)
    rm = RouteManager(WALL, cfg)
    t, stalled_at = 0.0, None
    for k in range(120):  # dithering: +-5 cm about the same point for 12 s
        t = k * 0.1
        plans, detours = rm.update(t, [situation(t, 0.5 + 0.05 * math.sin(k), held=1)])
        if detours and stalled_at is None:
            stalled_at = t
            assert plans and plans[0].reason == "stall" and plans[0].version == 2
            d = detours[0]
            assert d.valid_until_s == pytest.approx(t + cfg.detour_valid_s)
            assert d.advised_speed_mps == pytest.approx(cfg.detour_speed_frac * 0.4)
    assert stalled_at == pytest.approx(cfg.window_s, abs=0.11)
    assert rm.stalls["amr1"] >= 2  # it dithers on after the quiet period: guided again


def test_no_stall_while_moving_or_while_avoidance_steers_it() -> None:
    rm = RouteManager(WALL, RouteConfig(window_s=2.0))
    plan = rm.update(0.0, [situation(0.0, 0.0)])[0][0]
    (x0, y0), (x1, y1) = plan.waypoints[0], plan.waypoints[1]
    ux, uy = (x1 - x0) / math.dist((x0, y0), (x1, y1)), (y1 - y0) / math.dist((x0, y0), (x1, y1))
    for k in range(1, 60):
        rm.update(k * 0.1, [situation(k * 0.1, 0.0, held=1, advised=True)])  # waiting on advice
    for k in range(60, 100):  # 0.3 m/s along its first leg
        d = 0.03 * (k - 60)
        rm.update(k * 0.1, [situation(k * 0.1, x0 + d * ux, y0 + d * uy, held=1)])
    assert rm.stalls == {}


def _waits(rm: RouteManager, steps: int = 200) -> tuple[float, list]:
    """The robot held where it is (advised by the avoidance) for up to ``steps`` rounds of 0.1 s:
    the time of the first route sent after the first one, and that route (none: [])."""
    rm.update(0.0, [situation(0.0, 0.0)])
    for k in range(1, steps + 1):
        t = 0.1 * k
        plans, _ = rm.update(t, [situation(t, 0.0, held=1, advised=True)])
        if plans:
            return t, plans
    return math.inf, []


def test_a_robot_waiting_in_a_patrolled_aisle_is_routed_round_it() -> None:
    # two aisles to the goal past a block; an AGV patrols the short one (y = 0): the way round
    # is 9.2 m against 4 m
    block = Layout.from_geometry(machines=[[(1.0, 0.6), (3.0, 0.6), (3.0, 2.4), (1.0, 2.4)]],
                                 walls=[[(-1.0, -0.6), (5.0, -0.6), (5.0, 3.6), (-1.0, 3.6), (-1.0, -0.6)]])
    agv = ObstacleSpec(id="agv", radius_m=0.3, speed_mps=0.3, waypoints=((0.5, 0.0), (3.5, 0.0)), repeat="patrol",
                       route_known=True)
    cfg = RouteConfig(traffic_s=14.0)  # 14 s of waiting would have driven 5.6 m at 0.4 m/s: 4 + 5.6 > 9.2
    rm = RouteManager(block, cfg, patrols=patrol_layout(block, [agv]))
    rm.update(0.0, [situation(0.0, 0.0)])
    assert rm.route_points("amr1")[:, 1].max() < 0.6  # the short way, along the patrol
    t, plans = _waits(rm)
    assert plans[0].reason == "replan" and t == pytest.approx(14.0)
    assert max(y for _, y in plans[0].waypoints) > 2.4  # round the block, clear of the patrol
    # looked at every 5 s, the way round is taken once the wait would have driven 5.2 m: at 15 s
    assert _waits(RouteManager.knowing(block, [agv], RouteConfig(traffic_s=5.0)))[0] == pytest.approx(15.0)
    # it waits on the short way without patrols (the stall guard does not act while advised), and
    # where a cart parks in the long way round (a route round the patrol must not end at it)
    cart = ObstacleSpec(id="cart", radius_m=0.3, speed_mps=0.3, waypoints=((4.5, 3.0), (2.0, 3.0)), route_known=True)
    assert _waits(RouteManager(block, cfg)) == (math.inf, [])
    assert _waits(RouteManager.knowing(block, [agv, cart], cfg)) == (math.inf, [])
    assert _waits(RouteManager.knowing(block, [agv], cfg))[0] == pytest.approx(14.0)


def test_unreachable_goal_is_an_error_naming_robot_and_goal() -> None:
    cell = load_scenario("table1")
    check_routes(cell)  # open floor
    boxed = Layout.from_geometry(walls=[[(6.5, 6.5), (7.5, 6.5), (7.5, 7.5), (6.5, 7.5), (6.5, 6.5)]])
    with pytest.raises(NoRouteError, match=r"robot amr1: no route from its start \(3, 0.1\) to its goal \(3, 7\)"):
        check_routes(cell, Layout.from_geometry(walls=[[(2.0, 6.5), (4.0, 6.5), (4.0, 7.5), (2.0, 7.5), (2.0, 6.5)]]))
    check_routes(cell, boxed)  # a box elsewhere does not matter


def test_routes_keep_clear_of_where_one_way_vehicles_end_up_parked_where_they_can() -> None:
    from shapely.geometry import LineString, Point

    from cell.scenario import ObstacleSpec
    from workcell_server.routes import parking_layout

    cart = ObstacleSpec(id="cart", radius_m=0.35, speed_mps=0.6, waypoints=((9.0, 3.0), (5.0, 0.0)), route_known=True)
    patrol = ObstacleSpec(id="agv", radius_m=0.35, speed_mps=0.3, waypoints=((0.0, 3.0), (9.0, 3.0)),
                          repeat="patrol", route_known=True)
    open_floor = Layout.from_geometry()
    parked = parking_layout(open_floor, [cart, patrol])
    assert parked is not None and len(parked.machines) == 1  # only the one-way cart parks for good
    routes = RouteManager(open_floor, parked=parked)
    route = routes.route_from((0.0, 0.0), (10.0, 0.0), 0.25)
    assert LineString(route.waypoints).distance(Point(5.0, 0.0)) >= 0.35 + 0.25  # round the parked cart
    # a corridor the parked cart blocks: the route goes through anyway (the cart may not be there yet)
    corridor = Layout.from_geometry(walls=[[(-1.0, -0.6), (11.0, -0.6), (11.0, 0.6), (-1.0, 0.6), (-1.0, -0.6)]])
    blocked = RouteManager(corridor, parked=parking_layout(corridor, [cart]))
    assert blocked.route_from((0.0, 0.0), (10.0, 0.0), 0.25).length_m == pytest.approx(10.0)
    assert parking_layout(open_floor, [patrol]) is None


def test_a_route_keeps_the_space_time_planners_clearance_from_a_parked_vehicle() -> None:
    from shapely.geometry import LineString, Point

    from cell.scenario import ObstacleSpec

    # a 2 m aisle; a cart parks 0.4 m below its middle: the gap below it is too narrow for the robot,
    # the one above fits it with the planner's 0.25 m from the cart (and half the route margin)
    aisle = Layout.from_geometry(walls=[[(-1.0, -1.0), (11.0, -1.0), (11.0, 1.0), (-1.0, 1.0), (-1.0, -1.0)]])
    cart = ObstacleSpec(id="cart", radius_m=0.35, speed_mps=0.6, waypoints=((9.0, 3.0), (5.0, -0.4)), route_known=True)
    clear = 0.35 + 0.25 + RouteConfig().parked_clearance_m  # both radii and the clearance
    for config, keeps in ((RouteConfig(), True), (RouteConfig(parked_clearance_m=0.0), False)):
        route = RouteManager.knowing(aisle, [cart], config).route_from((0.0, 0.0), (10.0, 0.0), 0.25)
        gap = LineString(route.waypoints).distance(Point(5.0, -0.4))
        assert (gap >= clear - 1e-9) == keeps, (config, gap)


def test_a_robot_that_stopped_for_good_is_routed_round() -> None:
    from cell.routing import Layout
    from workcell_server.routes import RobotSituation, RouteManager

    layout = Layout.from_geometry(walls=[[(0, 0), (12, 0), (12, 4), (0, 4), (0, 0)]])
    routes = RouteManager(layout)

    def me(x: float) -> RobotSituation:
        return RobotSituation(id="amr1", t_s=0.0, x=x, y=2.0, goal=(11.0, 2.0), radius_m=0.25, max_speed_mps=0.5,
                              route_version=0, advised=False, done=False)

    routes.update(0.0, [me(1.0)])
    assert routes.route_points("amr1").tolist() == [[1.0, 2.0], [11.0, 2.0]]  # straight down the hall
    routes.block("amr2", 6.0, 2.0, 0.25, 1.0)  # a wreck on the way
    plans, _ = routes.update(1.0, [me(1.5)])
    pts = routes.route_points("amr1")
    assert plans and plans[0].reason == "replan" and len(pts) > 2
    assert min(abs(p[1] - 2.0) for p in pts[1:-1]) > 0.5  # round it, not through it
