"""The escape search: off the route into a side bay when a faster cart comes up a narrow aisle,
never closer than the radii and margin, within the robot's speed and acceleration; the distance
field goes round walls; a robot with no way out gets no escape."""

from __future__ import annotations

import math

import numpy as np

from cell.routing import Layout
from cell.scenario import ObstacleSpec
from workcell_server.config import load_workcell_config
from workcell_server.escape import EscapeSearch, _max_distance
from workcell_server.routes import RobotSituation, RouteManager
from workcell_server.spacetime import SpacetimeConfig, SpacetimePlanner
from workcell_server.views import MoverView, RobotView

GOAL = (10.0, 0.0)
# a 1.1 m aisle along x with a side bay 1.2 m wide and 1.65 m deep above x = 1.5 .. 2.7
AISLE = Layout.from_geometry(walls=[
    [(-4.0, -0.55), (12.0, -0.55)],
    [(-4.0, 0.55), (1.5, 0.55), (1.5, 2.2), (2.7, 2.2), (2.7, 0.55), (12.0, 0.55)],
])
CART = ObstacleSpec(id="cart", radius_m=0.3, speed_mps=0.8, waypoints=((-2.0, 0.0), (12.0, 0.0)), route_known=True)


def robot(x: float = 1.0, v: float = 0.4) -> RobotView:
    return RobotView(id="amr1", t_s=0.0, x=x, y=0.0, theta=0.0, v=v, omega=0.0, goal=GOAL, max_speed_mps=0.4,
                     max_turn_rate_radps=math.radians(100), max_accel_mps2=0.5, radius_m=0.25)


def on_way(way: np.ndarray, t: float, dx: float = 0.0, theta: float = 0.0) -> RobotView:
    """The robot where ``way`` (a plan's points, 0.2 s apart from t = 0) wants it at ``t`` (+ ``dx``), under way."""
    x, y = way[round(t / 0.2)]
    return RobotView(id="amr1", t_s=t, x=float(x) + dx, y=float(y), theta=theta, v=0.4, omega=0.0, goal=GOAL,
                     max_speed_mps=0.4, max_turn_rate_radps=math.radians(100), max_accel_mps2=0.5, radius_m=0.25)


def cart_at(t: float) -> MoverView:
    """The cart coming up the aisle behind the robot, as tracked at ``t``."""
    return MoverView(id="cart", t_s=t, x=-2.0 + 0.8 * t, y=0.0, vx=0.8, vy=0.0, radius_m=0.3)


def planner(**config: object) -> SpacetimePlanner:
    routes = RouteManager(AISLE)
    routes.update(0.0, [RobotSituation(id="amr1", t_s=0.0, x=1.0, y=0.0, goal=GOAL, radius_m=0.25,
                                       max_speed_mps=0.4, route_version=0, advised=False, done=False)])
    return SpacetimePlanner(load_workcell_config(), 0.1, SpacetimeConfig(**config), routes, {"cart": CART})


def test_pulls_into_a_side_bay_to_let_a_faster_cart_pass() -> None:
    cart = MoverView(id="cart", t_s=0.0, x=-2.0, y=0.0, vx=0.8, vy=0.0, radius_m=0.3)
    p = planner()
    (d,) = p.decide([robot()], [cart], 0.0)
    assert d.triggered and not d.fallback and d.plan is not None and p.escapes == {"amr1": 1}
    xy = np.array(d.plan.xy)
    t = d.plan.dt_s * np.arange(len(xy))
    assert xy[:, 1].max() > 0.55 + 0.25  # into the bay, clear of the aisle
    cart_x = -2.0 + 0.8 * t
    gap = np.hypot(xy[:, 0] - cart_x, xy[:, 1]) - (0.25 + 0.3)
    assert gap.min() >= p.st.margin_m - 0.1  # the margin, to within the grid
    step = np.hypot(*np.diff(xy, axis=0).T)
    assert np.all(step <= 0.4 * math.sqrt(2) * d.plan.dt_s + 1e-9)  # a grid diagonal at most


def test_without_the_escape_the_same_robot_is_caught_in_the_aisle() -> None:
    cart = MoverView(id="cart", t_s=0.0, x=-2.0, y=0.0, vx=0.8, vy=0.0, radius_m=0.3)
    p = planner(escape=False)
    (d,) = p.decide([robot()], [cart], 0.0)
    assert d.triggered and d.fallback and not p.escapes  # every sampled way meets the cart


def test_the_way_found_is_kept_while_it_holds_and_the_robot_is_on_it(monkeypatch) -> None:
    p = planner()
    cart = MoverView(id="cart", t_s=0.0, x=-2.0, y=0.0, vx=0.8, vy=0.0, radius_m=0.3)
    (d,) = p.decide([robot()], [cart], 0.0)
    assert p.escapes == {"amr1": 1}
    first = np.array(d.plan.xy)  # from t = 0 in 0.2 s steps
    searches = []
    plan = EscapeSearch.plan
    monkeypatch.setattr(EscapeSearch, "plan", lambda self, *a: searches.append(1) or plan(self, *a))

    later = cart_at(0.4)
    (d2,) = p.decide([on_way(first, 0.4)], [later], 0.4)
    assert not searches and p.escapes == {"amr1": 2} and not d2.fallback  # the same way, not a new search
    assert np.allclose(np.array(d2.plan.xy)[1:-2], first[3:])  # ... from where it has got to by now
    (d3,) = p.decide([on_way(first, 0.6, dx=-0.4)], [cart_at(0.6)], 0.6)
    assert d3.triggered and searches  # off the way by 0.4 m: it is searched afresh
    p._ways_kept["amr1"] = (0.0, np.array(first))  # the first way again, for a robot on it ...
    searches.clear()
    p.decide([on_way(first, 0.4, theta=math.pi)], [later], 0.4)
    assert searches  # ... but driving away from where it goes (a unicycle cannot go back at once)
    gone = MoverView(id="cart", t_s=0.6, x=11.0, y=0.0, vx=0.8, vy=0.0, radius_m=0.3)  # far ahead, going away
    (d4,) = p.decide([on_way(first, 0.6)], [gone], 0.6)
    assert not d4.triggered and "amr1" not in p._ways_kept  # released: no old way to come back to later


def search() -> EscapeSearch:
    return EscapeSearch(AISLE.obstacles, (-4.5, -1.0, 12.5, 2.7), radius_m=0.25)


def test_every_step_within_reach_of_the_robot() -> None:
    t = 0.2 * np.arange(31)
    far = np.full((1, len(t)), 50.0)  # one vehicle, far away
    way = search().plan(1.0, 0.0, 0.0, GOAL, 0.4, 0.5, t, far, far, np.full((1, len(t)), 0.8), t[1:])
    assert way is not None
    moved = np.hypot(way[:, 0] - 1.0, way[:, 1])
    limit = np.array([_max_distance(float(tk), 0.0, 0.4, 0.5) for tk in t[1:]])
    assert np.all(moved <= limit + 0.1 * math.sqrt(2) + 1e-9)  # from rest with the acceleration limit
    assert way[-1, 0] > 2.5  # on towards the goal


def test_a_robot_with_no_way_out_gets_none() -> None:
    t = 0.2 * np.arange(31)
    on_top = np.ones((1, len(t)))  # a vehicle standing on the robot
    assert search().plan(1.0, 0.0, 0.0, GOAL, 0.4, 0.5, t, on_top, 0 * on_top, np.full((1, len(t)), 0.8),
                         t[1:]) is None


def test_goal_distance_goes_round_walls() -> None:
    s = search()
    field = s.goal_field(GOAL)
    assert field[s.index(*GOAL)] == 0.0
    assert abs(field[s.index(6.0, 0.0)] - 4.0) < 0.1  # straight down the aisle
    assert field[s.index(5.0, 1.5)] > math.dist((5.0, 1.5), GOAL) + 3.0  # behind the wall: round its end
    bay = field[s.index(2.1, 1.6)]
    assert bay > math.dist((2.1, 1.6), GOAL) + 0.1  # out of the bay, then down the aisle


def test_a_kept_way_inside_the_margin_that_touches_nobody_is_held_when_no_clear_one_is_found(monkeypatch) -> None:
    """The robot is on its way into the bay when a person stands in the bay: the way now comes
    inside the margin (the margin of a vehicle of unknown route grows) but touches nobody, no
    fresh search finds a clear one, and every candidate in the aisle is hit by the cart: the way
    is held (not another way each round). A person standing where the way waits is touched: not held."""
    p = planner()
    (d,) = p.decide([robot()], [cart_at(0.0)], 0.0)
    first = np.array(d.plan.xy)  # into the bay to (1.9, 0.85), waits, and out again
    monkeypatch.setattr(EscapeSearch, "plan", lambda self, *a: None)  # no fresh way is found
    on_it, cart = on_way(first, 0.4), cart_at(0.4)
    beside = MoverView(id="person", t_s=0.4, x=2.45, y=1.45, vx=0.0, vy=0.0, radius_m=0.2)
    gap = np.hypot(first[:, 0] - 2.45, first[:, 1] - 1.45).min() - (0.25 + 0.2)
    assert 0.0 < gap < p.st.margin_m + p.st.spread_max_m  # inside the margin as it grows, no touch
    (held,) = p.decide([on_it], [cart, beside], 0.4)
    assert held.triggered and held.fallback  # not clear of the margins: said so
    assert np.allclose(np.array(held.plan.xy)[1:-2], first[3:])  # ... but the same way, from where it has got to
    p._ways_kept["amr1"] = (0.0, first)
    across = MoverView(id="person", t_s=0.4, x=1.9, y=1.2, vx=0.0, vy=0.0, radius_m=0.2)  # where the way waits
    (other,) = p.decide([on_it], [cart, across], 0.4)
    assert not np.allclose(np.array(other.plan.xy)[1:-2], first[3:]) and p._ways_kept["amr1"] is None


def test_no_escape_sends_a_robot_under_way_back_the_way_it_came() -> None:
    """The bay is 0.5 m behind the robot and the cart 3 m behind it. Standing, or driving towards
    the bay, the robot is sent back into it. Driving away from it at 0.4 m/s, it is not: it would
    have to turn round where it stands, and the next round would drop that way for the same
    reason (`_kept_way`). So it gets the best candidate in the aisle, said to be a fallback."""
    cart = MoverView(id="cart", t_s=0.0, x=-0.5, y=0.0, vx=0.8, vy=0.0, radius_m=0.3)
    for v, theta, sent_back in ((0.0, 0.0, True), (0.4, math.pi, True), (0.4, 0.0, False)):
        p = planner()
        me = RobotView(id="amr1", t_s=0.0, x=2.6, y=0.0, theta=theta, v=v, omega=0.0, goal=GOAL, max_speed_mps=0.4,
                       max_turn_rate_radps=math.radians(100), max_accel_mps2=0.5, radius_m=0.25)
        (d,) = p.decide([me], [cart], 0.0)
        xy = np.array(d.plan.xy)
        assert d.triggered and (xy[:, 1].max() > 0.55 + 0.25) == sent_back, (v, theta)  # into the bay or not
        assert (p.escapes == {"amr1": 1}) == sent_back and d.fallback != sent_back, (v, theta)


def test_a_robot_facing_away_from_its_route_turns_off_it_on_an_arc_where_every_candidate_is_hit() -> None:
    """A 1.1 m aisle with a bay to the west beside the robot, which faces north though its route
    goes south, and a cart coming up the aisle at 0.74 m/s. Every candidate along the route meets
    the cart, and without the escape search the robot was told to wait where it stood, in the
    cart's way. An arc from its own heading now turns it into the bay: it touches nothing (inside
    the margin, so said to be a fallback), keeps off the walls, and sets off the way it faces."""
    goal = (0.55, -4.0)
    aisle = Layout.from_geometry(walls=[[(1.1, -6.0), (1.1, 8.0)],
                                        [(0.0, -6.0), (0.0, 2.8), (-1.2, 2.8), (-1.2, 4.0), (0.0, 4.0), (0.0, 8.0)]])
    me = RobotView(id="amr1", t_s=0.0, x=0.55, y=3.4, theta=math.pi / 2, v=0.0, omega=0.0, goal=goal,
                   max_speed_mps=0.45, max_turn_rate_radps=math.radians(100), max_accel_mps2=0.5, radius_m=0.25)
    routes = RouteManager(aisle)
    routes.update(0.0, [RobotSituation(id="amr1", t_s=0.0, x=me.x, y=me.y, goal=goal, radius_m=0.25,
                                       max_speed_mps=0.45, route_version=0, advised=False, done=False)])
    cart = MoverView(id="cart", t_s=0.0, x=0.55, y=0.0, vx=0.0, vy=0.74, radius_m=0.3)
    p = SpacetimePlanner(load_workcell_config(), 0.1, SpacetimeConfig(escape=False), routes, {})
    (d,) = p.decide([me], [cart], 0.0)
    assert d.triggered and d.fallback and d.plan is not None
    xy = np.array(d.plan.xy)
    t = d.plan.dt_s * np.arange(len(xy))
    assert (np.hypot(xy[:, 0] - 0.55, xy[:, 1] - 0.74 * t) > 0.25 + 0.3).all()  # it touches nothing
    assert (aisle.clearance(xy[:, 0], xy[:, 1], 1.0) >= 0.25).all()  # ... not even a wall
    assert xy[:, 0].min() < 0.0  # in the bay
    assert xy[3, 1] > xy[0, 1]  # its first 0.6 s go north, the way the robot faces


def test_the_arcs_are_what_a_unicycle_can_drive() -> None:
    """Every arc: at most the top speed, speed changes within the acceleration limit, turns within
    the top rate, off along the robot's heading, and at rest by the horizon's end."""
    p = planner()
    me = robot(v=0.2)
    theta = 0.7
    px, py = p._arcs(me, theta, 1.0, 0.0, 0.2)
    dt = p.st.step_s
    xs, ys = np.hstack((np.full((len(px), 1), 1.0), px)), np.hstack((np.zeros((len(py), 1)), py))
    dx, dy = np.diff(xs, axis=1), np.diff(ys, axis=1)
    speed = np.hypot(dx, dy) / dt
    assert (speed <= me.max_speed_mps + 1e-9).all()
    assert (np.abs(np.diff(speed, axis=1)) <= me.max_accel_mps2 * dt + 1e-9).all()
    moving = np.hypot(dx, dy) > 1e-6
    heading = np.arctan2(dy, dx)
    # the chords of 0.2 s steps turn by the top rate's worth (a tenth more where the speed
    # changes within a step, which weighs its substeps unevenly)
    turn = np.abs(np.angle(np.exp(1j * np.diff(heading, axis=1))))[moving[:, 1:] & moving[:, :-1]]
    assert (turn <= 1.1 * me.max_turn_rate_radps * dt).all()
    first = np.angle(np.exp(1j * (heading[:, 0] - theta)))
    assert (np.abs(first) <= me.max_turn_rate_radps * dt).all()  # off along its heading, within a step's turn
    assert (speed[:, -1] < 1e-9).all()  # stopped


def test_a_bay_too_shallow_for_the_margin_is_pulled_into_with_half_of_it() -> None:
    """The same aisle and cart, but the bay only 0.65 m deep: in it, the robot keeps at most 0.2 m
    from the cart beyond the radii, less than the 0.25 m margin, so no way keeps the margins, and
    every candidate in the aisle is hit. The second look, with half the margin, finds the bay; the
    robot, at rest and facing down the aisle, can turn into it in time: it is sent there, said to
    be a fallback (inside the margin), and keeps clear of the cart and the walls. Without the
    second look it is sent on down the aisle, where the cart runs into it."""
    shallow = Layout.from_geometry(walls=[
        [(-4.0, -0.55), (12.0, -0.55)],
        [(-4.0, 0.55), (1.5, 0.55), (1.5, 1.2), (2.7, 1.2), (2.7, 0.55), (12.0, 0.55)],
    ])
    cart = MoverView(id="cart", t_s=0.0, x=-2.0, y=0.0, vx=0.8, vy=0.0, radius_m=0.3)
    gaps = {}
    for frac in (0.5, None):
        routes = RouteManager(shallow)
        routes.update(0.0, [RobotSituation(id="amr1", t_s=0.0, x=1.0, y=0.0, goal=GOAL, radius_m=0.25,
                                           max_speed_mps=0.4, route_version=0, advised=False, done=False)])
        p = SpacetimePlanner(load_workcell_config(), 0.1, SpacetimeConfig(escape_relaxed_frac=frac), routes,
                             {"cart": CART})
        (d,) = p.decide([robot(v=0.0)], [cart], 0.0)
        assert d.triggered and d.fallback and d.plan is not None
        xy = np.array(d.plan.xy)
        t = d.plan.dt_s * np.arange(len(xy))
        gaps[frac] = np.hypot(xy[:, 0] - (-2.0 + 0.8 * t), xy[:, 1]).min() - (0.25 + 0.3)
        if frac is not None:
            assert p.escapes == {"amr1": 1} and xy[:, 1].max() > 0.55  # into the bay
            assert (shallow.clearance(xy[:, 0], xy[:, 1], 1.0) >= 0.25).all()
    assert gaps[0.5] >= 0.5 * 0.25 - 0.1 and gaps[None] < 0.0  # half the margin, to within the grid; hit
