"""Route following onboard: the look-ahead point, the last leg, a held route through a lost link."""

from __future__ import annotations

import math

import numpy as np
import pytest

from cell.geometry import point_segment_distances
from protocol import keys
from protocol.link import LinkImpairment
from protocol.messages import RobotReport, Route, TickDone, VelocityCommand
from robot_agent.route_follow import CORNER_CUT_M, RouteFollower
from tests.robot_agent.test_node import CELL, frame, node

L_ROUTE = np.array([[3.0, 0.1], [3.0, 3.0], [6.0, 3.0], [6.0, 7.0]])  # two corners


def cut(corner, here, target) -> float:
    """How far [m] the line from ``here`` to ``target`` passes from a route ``corner``."""
    return float(point_segment_distances(np.asarray(corner), np.array([[*here, *target]]))[0])


def test_look_ahead_point_then_the_goal_on_the_last_leg() -> None:
    f = RouteFollower(1, L_ROUTE, 0.0, lookahead_m=1.0)
    (tx, ty), left = f.target(3.2, 1.0)  # beside the first leg
    assert (tx, ty) == pytest.approx((3.0, 2.0)) and left == pytest.approx(f.length_m - 0.9)
    (tx, ty), _ = f.target(3.0, 2.5)  # the look-ahead turns the first corner: only as far as the
    assert ty == 3.0 and 3.0 < tx < 3.5  # line to it passes that corner within CORNER_CUT_M
    assert cut(L_ROUTE[1], (3.0, 2.5), (tx, ty)) <= CORNER_CUT_M
    (tx, ty), _ = f.target(3.0, 3.0 - CORNER_CUT_M)  # that close to the corner: the full look-ahead
    assert (tx, ty) == pytest.approx((4.0 - CORNER_CUT_M, 3.0))
    (tx, ty), left = f.target(5.5, 3.0)  # the look-ahead turns the last corner: a point on the last leg
    assert tx == 6.0 and 3.0 < ty < 3.5 and left == pytest.approx(4.5)
    assert cut(L_ROUTE[2], (5.5, 3.0), (tx, ty)) <= CORNER_CUT_M
    f.target(6.0, 5.0)
    (tx, ty), left = f.target(6.0, 6.2)  # the goal within the look-ahead: the goal itself
    assert (tx, ty) == (6.0, 7.0) and left == pytest.approx(0.8)


def test_the_last_corner_is_not_cut_towards_the_goal() -> None:
    # a machine's corner 0.8 m inside the last bend: from 1 m before the bend the straight line to
    # the goal runs over it (fms 264: the robot steered at its goal from a look-ahead before the
    # last bend, ground along the corner of a machine and touched it)
    f = RouteFollower(1, L_ROUTE, 0.0, lookahead_m=1.2)
    corner = np.array([5.2, 3.8])
    for x, y in ((3.0, 1.5), (3.0, 3.0), (4.0, 3.0), (4.5, 3.0), (5.0, 3.0), (5.5, 3.0)):
        (tx, ty), _ = f.target(x, y)
        steered = np.array([[x, y, tx, ty]])  # the line from the robot to the point it steers at
        assert point_segment_distances(corner, steered)[0] >= 0.5 - 1e-9, (x, y)


def test_the_line_to_the_look_ahead_point_keeps_the_route_margin_at_a_machine_corner() -> None:
    # the route bends round a machine's corner, keeping 0.45 m (radius and margin) from both its
    # faces; a look-ahead 1.2 m along it, steered at from up the first leg, ran the line to it
    # within 0.21 m of the corner (0.17 m from a robot pushed 0.1 m off the route towards the
    # machine), less than the robot's radius (fms 224: the robot ground along a machine's corner,
    # its sonar avoidance swinging one way and the other, and touched it). Now at 0.33 (0.29) m
    corner = (3.45, 2.55)
    for dx in (0.0, 0.1):
        f = RouteFollower(1, L_ROUTE, 0.0, lookahead_m=1.2)
        for y in np.arange(1.0, 3.0, 0.05):
            x = 3.0 + dx * (y < 2.9)
            (tx, ty), _ = f.target(x, y)
            assert cut(corner, (x, y), (tx, ty)) >= 0.25, (x, y)
        assert (tx, ty) == pytest.approx((3.0 + 1.2 - 0.05, 3.0))  # past the corner, the full look-ahead


def test_a_robot_beside_the_route_end_still_has_the_way_to_its_goal_left() -> None:
    # pushed past the end of the last leg and off to the side: the projection is the end, but the
    # goal is still 0.3 m away (a goal law fed 0 m stopped the robot there for good)
    f = RouteFollower(1, L_ROUTE, 0.0, lookahead_m=1.0)
    for x, y in ((3.0, 1.5), (3.0, 3.0), (5.0, 3.0), (6.0, 5.0), (6.0, 6.5)):
        f.target(x, y)
    (tx, ty), left = f.target(6.1, 7.3)
    assert (tx, ty) == (6.0, 7.0) and left == pytest.approx(math.hypot(0.1, 0.3))


def test_progress_never_jumps_to_a_later_pass() -> None:
    u = np.array([[0.0, 0.0], [4.0, 0.0], [4.0, 1.0], [0.0, 1.0]])  # there and back, 1 m apart
    f = RouteFollower(1, u, 0.0, lookahead_m=0.5)
    for x in (0.5, 1.0, 1.5):  # pushed towards the way back by avoidance: still on the way out
        f.target(x, 0.6)
    assert f.s_m == pytest.approx(1.5)


def route(version: int, t: float = 0.0) -> Route:
    return Route(sender="workcell", t_sim=t, tick=round(t / 0.1), robot_id="amr1", version=version, valid_from=t,
                 goal=(6.0, 7.0), waypoints=tuple(map(tuple, L_ROUTE)))


def bearing(out, x: float, y: float) -> float:
    cmd = next(m for _, m in out if isinstance(m, VelocityCommand))
    return cmd.omega


def test_agent_follows_a_held_route_through_a_lost_link() -> None:
    n = node()
    n.on_message(keys.robot_key(CELL, "amr1", "route"), route(1), 0.0)
    out = frame(n, 0, workcell=False, x=3.0, y=2.6, theta=math.pi / 2)
    report = next(m for _, m in out if isinstance(m, RobotReport))
    assert report.route_version == 1 and n.counters.routes_applied == 1
    # heading +y just before the first corner: the look-ahead is round the corner to the right
    assert bearing(out, 3.0, 2.6) < 0.0
    for k in range(1, 30):  # the link goes silent: nothing more arrives, the route is still held
        out = frame(n, k, workcell=False, x=3.0, y=2.6, theta=math.pi / 2)
        assert bearing(out, 3.0, 2.6) < 0.0
    assert n.counters.route_ticks == 30 and n.counters.routes_received == 1


def test_an_older_version_never_replaces_a_newer_one_and_a_lost_route_changes_nothing() -> None:
    n = node()
    n.on_message(keys.robot_key(CELL, "amr1", "route"), route(2), 0.0)
    n.on_message(keys.robot_key(CELL, "amr1", "route"), route(1), 0.0)
    frame(n, 0, workcell=False)
    assert n._route is not None and n._route.version == 2
    lossy = node(downlink=LinkImpairment(loss=1.0, seed=1))
    lossy.on_message(keys.robot_key(CELL, "amr1", "route"), route(1), 0.0)
    out = frame(lossy, 0, workcell=False, x=3.0, y=2.6, theta=math.pi / 2)
    assert lossy._route is None and abs(bearing(out, 3.0, 2.6)) < 0.5  # straight on for the goal


def test_lockstep_waits_for_a_route_the_workcell_announced() -> None:
    n = node()
    frame(n, 0)
    n.on_message(keys.sim_key(CELL, "tick_done"), TickDone(sender="workcell", tick=0, routes={"amr1": 1}), 0.0)
    assert frame(n, 1) == []  # TickDone 0 says a route is on its way
    out = n.on_message(keys.robot_key(CELL, "amr1", "route"), route(1, t=0.0), 0.0)
    assert any(isinstance(m, VelocityCommand) for _, m in out)


def test_a_robot_facing_away_from_its_route_turns_in_place_towards_it() -> None:
    # the look-ahead is up the first leg (+y); the robot faces down it, and its planner would not
    # turn (as the sonar avoidance may not, beside a wall): it stands and turns at its top rate
    from robot_agent.node import AgentNode
    from tests.robot_agent.test_plan_follow import Straight

    n = AgentNode(node().config, Straight())
    n.on_message(keys.robot_key(CELL, "amr1", "route"), route(1), 0.0)
    out = frame(n, 0, workcell=False, x=3.0, y=1.0, theta=-math.pi / 2 + 0.2)
    cmd = next(m for _, m in out if isinstance(m, VelocityCommand))
    assert cmd.v == 0.0 and cmd.omega == pytest.approx(n.config.robot.max_turn_rate_radps)  # the short way: left
