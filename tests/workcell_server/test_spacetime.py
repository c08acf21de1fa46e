"""The space-time planner on hand-made encounters: leave a clear robot alone, wait for a crossing
vehicle on a known route, keep to one side for a head-on one, never step sideways when waiting."""

from __future__ import annotations

import math

import numpy as np

from cell.routing import Layout
from cell.scenario import ObstacleSpec
from workcell_server.config import load_workcell_config
from workcell_server.routes import RobotSituation, RouteManager
from workcell_server.spacetime import SpacetimeConfig, SpacetimePlanner
from workcell_server.views import MoverView, RobotView

GOAL = (10.0, 0.0)


def robot(x: float = 0.0, v: float = 0.4) -> RobotView:
    return RobotView(id="amr1", t_s=0.0, x=x, y=0.0, theta=0.0, v=v, omega=0.0, goal=GOAL, max_speed_mps=0.4,
                     max_turn_rate_radps=math.radians(100), max_accel_mps2=0.5, radius_m=0.25)


def planner(known: dict | None = None, layout: Layout | None = None) -> SpacetimePlanner:
    routes = None
    if layout is not None:
        routes = RouteManager(layout)
        routes.update(0.0, [RobotSituation(id="amr1", t_s=0.0, x=0.0, y=0.0, goal=GOAL, radius_m=0.25,
                                           max_speed_mps=0.4, route_version=0, advised=False, done=False)])
    return SpacetimePlanner(load_workcell_config(), 0.1, SpacetimeConfig(), routes, known or {})


def test_a_clear_route_is_left_alone() -> None:
    far = MoverView(id="agv", t_s=0.0, x=5.0, y=6.0, vx=0.3, vy=0.0, radius_m=0.3)
    (d,) = planner().decide([robot()], [far], 0.0)
    assert not d.triggered and d.subgoal is None and "agv" in d.c_now


def test_waits_for_a_forklift_crossing_on_a_known_route() -> None:
    # the forklift comes down x = 2 and crosses the robot's line at t ~ 4 s, when the robot would be there
    spec = ObstacleSpec(id="fork", radius_m=0.5, speed_mps=0.5, waypoints=((2.0, 2.0), (2.0, -8.0)), route_known=True)
    fork = MoverView(id="fork", t_s=0.0, x=2.0, y=2.0, vx=0.0, vy=-0.5, radius_m=0.5)
    (d,) = planner({"fork": spec}).decide([robot(x=0.3)], [fork], 0.0)
    assert d.triggered and d.target_id == "fork"
    assert d.advised_speed_mps is not None and d.advised_speed_mps < 0.4  # slows down or waits
    assert d.subgoal is not None and d.subgoal[0] > 0.3  # still facing along its route


def test_keeps_to_one_side_for_a_head_on_vehicle_and_sticks_to_it() -> None:
    p = planner()
    cart = MoverView(id="cart", t_s=0.0, x=4.0, y=0.05, vx=-0.4, vy=0.0, radius_m=0.3)
    (d,) = p.decide([robot()], [cart], 0.0)
    assert d.triggered and d.subgoal is not None and abs(d.subgoal[1]) > 0.1
    side = math.copysign(1.0, d.subgoal[1])
    cart2 = MoverView(id="cart", t_s=0.0, x=3.6, y=-0.05 * side, vx=-0.4, vy=0.0, radius_m=0.3)  # drifts over
    (d2,) = p.decide([robot(x=0.05)], [cart2], 0.0)
    assert d2.subgoal is not None and math.copysign(1.0, d2.subgoal[1]) == side  # no flip-flop


def test_a_waiting_candidate_does_not_move_sideways() -> None:
    p = planner()
    px, py, _ = p._rollout(p._route(robot(v=0.0), 0.0, 0.0), robot(v=0.0), 0.0, 0.0, 0.0)
    n_f = len(p.st.speed_fracs)
    wait = [k for k in range(px.shape[0]) if p.st.speed_fracs[k % n_f] == 0.0]
    assert np.allclose(px[wait], 0.0) and np.allclose(py[wait], 0.0)
    go_left = p.st.offsets_m.index(max(p.st.offsets_m)) * n_f  # full speed, full left offset
    assert np.all(np.abs(np.diff(py[go_left])) <= p.st.lateral_slope * np.abs(np.diff(px[go_left])) + 1e-9)


def p_pred(p: SpacetimePlanner):
    from workcell_server.predict import predict_agents

    return predict_agents([robot()], [MoverView(id="cart", t_s=0.0, x=4.0, y=0.0, vx=-0.4, vy=0.0, radius_m=0.3)], 0.0)


def p_futures(p: SpacetimePlanner, cart: MoverView):
    pred = p_pred(p)
    fx, fy = p._futures(pred, [cart])
    return fx, fy


def test_walls_count_as_contacts() -> None:
    wall = Layout.from_geometry(walls=[[(-1.0, 0.55), (12.0, 0.55)], [(-1.0, -0.55), (12.0, -0.55)]])  # a 1.1 m aisle
    p = planner(layout=wall)
    cart = MoverView(id="cart", t_s=0.0, x=4.0, y=0.0, vx=-0.4, vy=0.0, radius_m=0.3)
    (d,) = p.decide([robot()], [cart], 0.0)
    assert d.triggered and d.subgoal is not None
    assert abs(d.subgoal[1]) <= 0.55 - 0.25  # no pulling aside into a wall of the narrow aisle
    px, py, _ = p._rollout(p._route(robot(), 0.0, 0.0), robot(), 0.0, 0.0, 0.4)
    contact, _, _ = p._contacts(px, py, p_pred(p), 1, np.array([0]), *p_futures(p, cart), 0.25)  # rows: cart, robot
    n_f = len(p.st.speed_fracs)
    wide = [k for k in range(px.shape[0]) if abs(p.st.offsets_m[k // n_f]) >= 0.5 and p.st.speed_fracs[k % n_f] > 0]
    assert np.all(np.isfinite(contact[wide]))  # every wide swerve touches a wall
