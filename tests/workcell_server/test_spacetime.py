"""The space-time planner on hand-made encounters: leave a clear robot alone, wait for a crossing
vehicle on a known route, keep to one side for a head-on one, never step sideways when waiting."""

from __future__ import annotations

import math

import numpy as np
import pytest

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


def test_a_robot_advised_before_is_left_to_its_route_as_a_fresh_one_would_be() -> None:
    # a robot advised in one round goes straight to the full search in the next; where its
    # nominal row is clear there, it is left to its route exactly as without that round before
    head_on = MoverView(id="cart", t_s=0.0, x=3.0, y=0.0, vx=-0.4, vy=0.0, radius_m=0.3)
    gone = MoverView(id="cart", t_s=0.1, x=5.0, y=6.0, vx=0.3, vy=0.0, radius_m=0.3)
    p = planner()
    (first,) = p.decide([robot()], [head_on], 0.0)
    assert first.triggered and "amr1" in p._ways_kept  # held as advised in the round before
    (d,) = p.decide([robot()], [gone], 0.1)
    (fresh,) = planner().decide([robot()], [gone], 0.1)
    assert not d.triggered and d == fresh and "amr1" not in p._ways_kept
    (again,) = p.decide([robot()], [head_on], 0.2)
    assert again.triggered and again == planner().decide([robot()], [head_on], 0.2)[0]  # nothing kept


def test_yields_to_a_forklift_crossing_on_a_known_route() -> None:
    # the forklift comes down x = 2 and crosses the robot's line at t ~ 4 s, when the robot would be there
    spec = ObstacleSpec(id="fork", radius_m=0.5, speed_mps=0.5, waypoints=((2.0, 2.0), (2.0, -8.0)), route_known=True)
    fork = MoverView(id="fork", t_s=0.0, x=2.0, y=2.0, vx=0.0, vy=-0.5, radius_m=0.5)
    p = planner({"fork": spec})
    (d,) = p.decide([robot(x=0.3)], [fork], 0.0)
    assert d.triggered and d.target_id == "fork" and not d.fallback and d.plan is not None
    # the plan passes behind the forklift or waits for it: never within both radii + the margin
    t = d.plan.t0_s + d.plan.dt_s * np.arange(len(d.plan.xy))
    xy = np.array(d.plan.xy)
    gap = np.hypot(xy[:, 0] - 2.0, xy[:, 1] - (2.0 - 0.5 * t)) - (0.25 + 0.5)
    assert gap.min() >= p.st.margin_m - 1e-9
    # ... and keeps moving towards the goal (+x) by the end of the plan
    assert xy[-1, 0] > 0.3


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
    px, py, _ = p._rollout(*p._route(robot(v=0.0), 0.0, 0.0), robot(v=0.0), 0.0, 0.0, 0.0)
    wait = [k for k in range(px.shape[0]) if fraction(p, k) == 0.0]
    assert np.allclose(px[wait], 0.0) and np.allclose(py[wait], 0.0)
    go_left = p.st.offsets_m.index(max(p.st.offsets_m)) * p._profiles  # full speed, full left offset
    assert np.all(np.abs(np.diff(py[go_left])) <= p.st.lateral_slope * np.abs(np.diff(px[go_left])) + 1e-9)


def fraction(p: SpacetimePlanner, k: int) -> float | None:
    """The speed fraction of candidate row ``k`` (None: the pull-over profile)."""
    f = k % p._profiles
    return p.st.speed_fracs[f] if f < len(p.st.speed_fracs) else None


def test_a_pull_over_candidate_reaches_its_offset_and_waits_there() -> None:
    p = planner()
    px, py, _ = p._rollout(*p._route(robot(v=0.0), 0.0, 0.0), robot(v=0.0), 0.0, 0.0, 0.0)
    for o, offset in enumerate(p.st.offsets_m):
        k = o * p._profiles + len(p.st.speed_fracs)  # the row after the fractions
        assert fraction(p, k) is None
        assert np.isclose(py[k, -4:], offset, atol=0.02).all()  # there (to the way's sampling), and waiting
        assert np.allclose(np.diff(px[k, -4:]), 0.0)
        assert px[k, -1] <= abs(offset) / p.st.lateral_slope + 0.02  # no farther on than pulling over takes


@pytest.mark.parametrize("offset", [0.8, -0.8])  # the inside of the left turn, then the outside
def test_candidates_round_a_corner_keep_their_offset_and_the_robots_speed(offset: float) -> None:
    from workcell_server.spacetime import _Path

    p = planner()
    path = _Path.of(np.array([[0.0, 0.0], [2.0, 0.0], [2.0, 4.0]]))  # east, then a left turn north
    fast = RobotView(id="amr1", t_s=0.0, x=0.5, y=offset, theta=0.0, v=0.4, omega=0.0, goal=(2.0, 4.0),
                     max_speed_mps=0.4, max_turn_rate_radps=math.radians(100), max_accel_mps2=None, radius_m=0.25)
    px, py, s_end = p._rollout(path, 0.5, fast, 0.5, offset, 0.4, (offset,), (1.0,))
    xy = np.concatenate(([[0.5, offset]], np.stack([px[0], py[0]], -1)))
    step = np.hypot(*np.diff(xy, axis=0).T)
    # no jump round the corner: the robot's own speed throughout (a step across the corner is a chord)
    assert step.max() <= 0.4 * p.st.step_s + 1e-9 and np.isclose(np.median(step), 0.4 * p.st.step_s)
    # ... on the offset lines: y = offset along the first leg, x = 2 - offset along the second
    # (the inside turns where the two lines meet; the outside cuts straight across from the end of
    # the one, (2, offset), to the start of the other, (2 - offset, 0))
    on_line = np.isclose(xy[:, 1], offset) | np.isclose(xy[:, 0], 2.0 - offset)
    across = np.isclose(xy[:, 0] - xy[:, 1], 2.0 - offset, atol=0.05) & (xy[:, 0] >= 2.0 - 1e-9)  # to the sampling
    assert np.all(on_line | (across if offset < 0.0 else False)) and (offset > 0.0 or across.sum() > 3)
    # progress along the route is the way driven less the corner the inside saves (or plus the outside's)
    driven = 0.4 * p.st.horizon_s
    assert (s_end[0] - 0.5 > driven) if offset > 0.0 else (s_end[0] - 0.5 < driven)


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
    px, py, _ = p._rollout(*p._route(robot(), 0.0, 0.0), robot(), 0.0, 0.0, 0.4)
    contact, _, _, _, _ = p._contacts(px, py, p_pred(p), np.array([0]), *p_futures(p, cart), np.zeros(2, bool), 0.25,
                                   0.0, 0.0, p._nominal)
    wide = [k for k in range(px.shape[0]) if abs(p.st.offsets_m[k // p._profiles]) >= 0.5 and fraction(p, k) != 0.0]
    assert np.all(np.isfinite(contact[wide]))  # every wide swerve touches a wall


@pytest.mark.parametrize("miss_m, slack_m, touches", [(0.01, 0.03, True), (0.05, 0.03, False), (0.01, 0.0, False)])
def test_a_held_way_that_misses_a_vehicle_by_less_than_the_touch_slack_touches_it(miss_m: float, slack_m: float,
                                                                                    touches: bool) -> None:
    # the escape way of the round before waits beside the lane of a cart coming down it: a robot
    # is never exactly where its way says, so a miss of 1 cm is taken for the contact it would be
    # (fms 506 and 589 at 200 ms), and such a way is not held
    p = SpacetimePlanner(load_workcell_config(), 0.1, SpacetimeConfig(touch_slack_m=slack_m), None, {})
    cart = MoverView(id="cart", t_s=0.0, x=4.0, y=0.0, vx=-0.4, vy=0.0, radius_m=0.3)
    y = 0.25 + 0.3 + miss_m
    p._ways_kept["amr1"] = (0.0, np.tile([2.0, y], (len(p._t) + 1, 1)))
    kept = p._kept_way(robot(x=2.0, v=0.0), p_pred(p), np.array([0]), *p_futures(p, cart), np.zeros(2, bool), 2.0,
                       y, 0.0)
    assert kept is not None and np.isfinite(kept.first)  # inside the margin either way
    assert np.isfinite(kept.hard) == touches
    _, hard, _, _, _ = p._contacts(kept.way[None, :, 0], kept.way[None, :, 1], p_pred(p), np.array([0]),
                                   *p_futures(p, cart), np.zeros(2, bool), 0.25, 2.0, y, 0, risk=False)
    assert not np.isfinite(hard[0])  # the candidates' own touch: the true radii


def test_who_is_met_after_arriving_is_not_named() -> None:
    # the nominal candidate meets the head-on cart at some step: where it has arrived by then, the
    # cart is neither a contact nor the one the advice names (nor a robot to keep right for)
    p = planner()
    cart = MoverView(id="cart", t_s=0.0, x=4.0, y=0.0, vx=-0.4, vy=0.0, radius_m=0.3)
    px, py, _ = p._rollout(*p._route(robot(), 0.0, 0.0), robot(), 0.0, 0.0, 0.4)
    args = (p_pred(p), np.array([0]), *p_futures(p, cart), np.zeros(2, bool), 0.25, 0.0, 0.0, p._nominal)
    contact, _, _, _, who = p._contacts(px, py, *args)
    assert who == "cart" and np.isfinite(contact[p._nominal])
    meet = int(np.flatnonzero(np.isfinite(contact[p._nominal]) & (p._t >= contact[p._nominal]))[0])
    for arrive, named in ((meet, None), (meet + 1, "cart")):  # arrived at the step it meets / one after
        done = np.zeros(px.shape, bool)
        done[:, arrive:] = True
        contact, _, _, _, who = p._contacts(px, py, *args, done=done)
        assert who == named and np.isfinite(contact[p._nominal]) == (named is not None)


def test_advice_carries_the_chosen_candidate_as_a_time_stamped_plan() -> None:
    spec = ObstacleSpec(id="fork", radius_m=0.5, speed_mps=0.5, waypoints=((2.0, 2.0), (2.0, -8.0)), route_known=True)
    fork = MoverView(id="fork", t_s=0.0, x=2.0, y=2.0, vx=0.0, vy=-0.5, radius_m=0.5)
    p = planner({"fork": spec})
    (d,) = p.decide([robot(x=0.3)], [fork], 1.5)
    assert d.triggered and d.plan is not None
    st = p.st
    assert d.plan.t0_s == 1.5 and d.plan.dt_s == st.step_s
    assert len(d.plan.xy) == len(d.plan.v) == round(st.horizon_s / st.step_s) + 1 >= 26  # 5 s and more
    assert d.plan.xy[0] == pytest.approx((0.3 + 0.4 * 1.5, 0.0))  # from its position predicted to t = 1.5 s
    steps = np.hypot(*np.diff(np.array(d.plan.xy), axis=0).T)
    assert np.all(steps <= 0.4 * st.step_s + 1e-9)  # never faster than the top speed
    assert min(d.plan.v) < 0.4  # it slows down or waits for the forklift somewhere in the plan
    assert SpacetimePlanner(load_workcell_config(), 0.1, SpacetimeConfig(send_plan=False), None,
                            {"fork": spec}).decide([robot(x=0.3)], [fork], 1.5)[0].plan is None


def test_a_person_walking_at_a_machine_is_predicted_to_stop_at_it() -> None:
    block = Layout.from_geometry(machines=[[(3.0, -1.0), (5.0, -1.0), (5.0, -3.0), (3.0, -3.0)]])
    p = planner(layout=block)
    person = MoverView(id="op", t_s=0.0, x=4.0, y=1.0, vx=0.0, vy=-0.6, radius_m=0.3)  # walks down at the block
    fx, fy = p._futures(p_pred_of(p, person), [person])
    assert fy[0].min() == pytest.approx(-1.0 + 0.3)  # stops with its radius short of the face
    assert np.allclose(fx[0], 4.0) and fy[0][0] == pytest.approx(1.0 - 0.6 * p.st.step_s)


def p_pred_of(p: SpacetimePlanner, mover: MoverView):
    from workcell_server.predict import predict_agents
    return predict_agents([robot()], [mover], 0.0)


def test_robots_are_planned_jointly_the_later_round_the_earlier_ones_plan() -> None:
    # two robots head-on on one line: amr1 (first by id) plans first; amr2 plans round amr1's plan,
    # so they do not both dodge to the same side, and keep right means opposite sides of the line
    p = planner()
    a = RobotView(id="amr1", t_s=0.0, x=0.0, y=0.0, theta=0.0, v=0.4, omega=0.0, goal=(10.0, 0.0), max_speed_mps=0.4,
                  max_turn_rate_radps=math.radians(100), max_accel_mps2=0.5, radius_m=0.25)
    b = RobotView(id="amr2", t_s=0.0, x=4.0, y=0.0, theta=math.pi, v=0.4, omega=0.0, goal=(-6.0, 0.0),
                  max_speed_mps=0.4, max_turn_rate_radps=math.radians(100), max_accel_mps2=0.5, radius_m=0.25)
    d2, d1 = p.decide([b, a], [], 0.0)  # input order does not set the priority
    assert d1.triggered and not d1.fallback and d1.plan is not None
    xy1 = np.array(d1.plan.xy)
    assert xy1[-1, 1] < 0.0  # amr1 (heading +x) keeps right: to -y
    # amr2 plans round amr1's plan: its own route at top speed now clears it, so it is left alone
    assert not d2.triggered
    t = d1.plan.t0_s + d1.plan.dt_s * np.arange(len(xy1))
    gap = np.hypot(xy1[:, 0] - (4.0 - 0.4 * t), xy1[:, 1]) - 0.5
    assert gap.min() >= p.st.margin_m - 1e-9
    # planned alone, without amr1's plan, amr2 would have been advised too (both would dodge)
    (alone,) = planner().decide([b], [MoverView(id="amr1", t_s=0.0, x=0.0, y=0.0, vx=0.4, vy=0.0, radius_m=0.25)], 0.0)
    assert alone.triggered


def test_a_robot_meeting_another_robot_keeps_right_even_when_the_left_looks_as_good() -> None:
    # head-on on near lines, amr1 0.1 m to its left of amr2's: dodging further left looks as cheap,
    # but each robot keeping right is a rule both follow without the other's plan (over a delayed
    # link the plans cross; sides chosen each on its own flip round to round and meet)
    def view(rid: str, x: float, y: float, theta: float, goal: tuple[float, float]) -> RobotView:
        return RobotView(id=rid, t_s=0.0, x=x, y=y, theta=theta, v=0.4, omega=0.0, goal=goal, max_speed_mps=0.4,
                         max_turn_rate_radps=math.radians(100), max_accel_mps2=0.5, radius_m=0.25)

    a, b = view("amr1", 0.0, 0.1, 0.0, (10.0, 0.1)), view("amr2", 4.0, -0.1, math.pi, (-6.0, -0.1))
    d1, _ = planner().decide([a, b], [], 0.0)
    assert d1.triggered and d1.plan is not None and d1.plan.xy[-1][1] < 0.0  # to its right, -y
    old = SpacetimePlanner(load_workcell_config(), 0.1, SpacetimeConfig(w_left_robot=0.3), None, {})
    o1, _ = old.decide([a, b], [], 0.0)
    assert o1.plan is not None and o1.plan.xy[-1][1] > 0.0  # with the vehicles' weak keep-right it went left
    # the same for the robot planned second (priority is by id): amr1 now the one heading -x
    a2, b2 = view("amr2", 0.0, 0.1, 0.0, (10.0, 0.1)), view("amr1", 4.0, -0.1, math.pi, (-6.0, -0.1))
    _, e1 = planner().decide([a2, b2], [], 0.0)
    assert e1.triggered and e1.plan is not None and e1.plan.xy[-1][1] > 0.0  # heading -x, its right is +y


def test_a_robot_pushed_off_its_route_is_given_the_route_its_candidates_follow() -> None:
    # a block the route passes below; the robot's avoidance has pushed it above the block, 2 m off
    # the route: the candidates run along a route planned afresh from there (on over the top), and
    # that route becomes the robot's own, so left alone it follows the one that was checked
    block = Layout.from_geometry(machines=[[(4.0, -0.6), (6.0, -0.6), (6.0, 2.0), (4.0, 2.0)]])
    p = planner(layout=block)
    assert p.routes is not None
    below = p.routes.route_points("amr1")
    assert below is not None and below[:, 1].min() < -0.6  # round the bottom of the block
    up = RobotView(id="amr1", t_s=1.0, x=4.5, y=2.6, theta=0.0, v=0.0, omega=0.0, goal=GOAL, max_speed_mps=0.4,
                   max_turn_rate_radps=math.radians(100), max_accel_mps2=0.5, radius_m=0.25)
    (d,) = p.decide([up], [], 1.1)
    assert not d.triggered
    route = p.routes.route_points("amr1")
    assert route is not None and tuple(route[0]) == pytest.approx((4.5, 2.6)) and route[:-1, 1].min() > 2.0
    sent, _ = p.routes.update(1.1, [RobotSituation(id="amr1", t_s=1.0, x=4.5, y=2.6, goal=GOAL, radius_m=0.25,
                                                   max_speed_mps=0.4, route_version=1, advised=False, done=False)])
    assert [plan.version for plan in sent] == [2]  # sent to the robot with the next routes
    # on its route, nothing is planned afresh
    p.decide([up], [], 1.2)
    assert p.routes.route_points("amr1") is route


def test_what_a_candidate_would_meet_after_it_has_arrived_does_not_count() -> None:
    # a cart on a known route crosses the goal 2 s after the robot gets there: a robot at its goal
    # is done (the world stops it, nothing hits it there), so it is left to drive in; where arriving
    # is not the end (production: it docks and goes on), it is held back
    spec = ObstacleSpec(id="cart", radius_m=0.3, speed_mps=0.5, waypoints=((10.0, 3.0), (10.0, -8.0)), route_known=True)
    cart = MoverView(id="cart", t_s=0.0, x=10.0, y=3.0, vx=0.0, vy=-0.5, radius_m=0.3)
    near_goal = robot(x=8.5)
    done = SpacetimePlanner(load_workcell_config(), 0.1, SpacetimeConfig(), None, {"cart": spec}, arrival_m=0.15)
    (d,) = done.decide([near_goal], [cart], 0.0)
    assert not d.triggered
    (held,) = planner({"cart": spec}).decide([near_goal], [cart], 0.0)
    assert held.triggered and held.target_id == "cart"
    with pytest.raises(ValueError, match="arrival_m"):
        SpacetimePlanner(load_workcell_config(), 0.1, arrival_m=0.0)


def test_the_workcell_takes_a_robot_at_its_goal_for_done_unless_it_docks_there_and_goes_on() -> None:
    from cell.scenario import load_scenario
    from workcell_server.main import build_node, build_parser

    for name, done in (("shop_floor", True), ("shop_floor_fleet", False)):  # the fleet does transport jobs
        node = build_node(build_parser().parse_args(["--cell-file", name]))
        assert node.planner is not None
        assert node.planner.arrival_m == (load_scenario(name).goal_tolerance_m if done else None)


def test_plans_start_at_the_next_tick_unless_the_workcell_is_told_their_arrival() -> None:
    from workcell_server.main import build_node, build_parser

    for flags, next_tick in (([], True), (["--plan-from", "arrival"], False), (["--plan-from", "next_tick"], True)):
        node = build_node(build_parser().parse_args(["--cell-file", "shop_floor", *flags]))
        assert node.planner is not None and node.planner.plans_from_next_tick == next_tick, flags
    paper = build_node(build_parser().parse_args(["--cell-file", "shop_floor", "--strategy", "paper"]))
    assert paper.planner is not None and not paper.planner.plans_from_next_tick  # it plans for the arrival


def _random_knots(rng: np.random.Generator, rows: int, knots: int) -> np.ndarray:
    """(rows, knots) nondecreasing, with runs of equal knots (a way that holds at its end) and
    rows of one repeated knot (a route of no length)."""
    xp = np.sort(rng.random((rows, knots)) * rng.uniform(0.01, 20.0), axis=1)
    xp[:, 0] = 0.0
    hold = rng.random(rows) < 0.3
    xp[hold, knots // 2:] = xp[hold, knots // 2:knots // 2 + 1]
    xp[rng.random(rows) < 0.1] = 0.0
    return xp


def test_path_points_are_np_interp_to_the_last_bit() -> None:
    """_Path.at and at1 find the segment once for x, y and the normal: the numbers must stay
    np.interp's (lockstep runs are compared byte for byte across versions)."""
    from cell.geometry import clamp
    from workcell_server.spacetime import _Path

    rng = np.random.default_rng(7)
    for _ in range(300):
        pts = rng.normal(size=(int(rng.integers(2, 8)), 2)) * rng.uniform(0.1, 10.0)
        if rng.random() < 0.3:  # a repeated vertex: a segment of no length
            pts[int(rng.integers(1, len(pts)))] = pts[int(rng.integers(0, len(pts)))]
        path = _Path.of(pts)
        s = np.concatenate([rng.uniform(-1.0, path.cum[-1] + 1.0, size=40), path.cum, [-0.0, path.cum[-1]]])
        c = clamp(s, 0.0, path.cum[-1])
        want = np.stack([np.interp(c, path.cum, pts[:, 0]), np.interp(c, path.cum, pts[:, 1])], -1)
        i = clamp(np.searchsorted(path.cum, c, side="right") - 1, 0, len(path.dirs) - 1)
        normal = np.stack([-path.dirs[i, 1], path.dirs[i, 0]], -1)
        xy, nrm = path.at(s.reshape(1, -1))  # (1, S): the shape is kept
        assert np.array_equal(xy.reshape(-1, 2), want) and np.array_equal(nrm.reshape(-1, 2), normal)
        for k in range(0, len(s), 7):
            assert path.at1(float(s[k])) == (*want[k].tolist(), *normal[k].tolist())


def test_rows_are_interpolated_as_np_interp_does_each_row() -> None:
    from workcell_server.spacetime import _interp_rows, _slopes_rows

    rng = np.random.default_rng(8)
    for _ in range(300):
        rows, knots = int(rng.integers(1, 10)), int(rng.integers(2, 65))
        xp = _random_knots(rng, rows, knots)
        x = rng.random((rows, 3, 20)) * (xp.max() + 1.0) - 0.3  # below the first knot, between, past the last
        x[:, 0, :min(20, knots)] = xp[:, :20]  # on the knots, and next to them
        x[:, 1, :min(20, knots)] = np.nextafter(xp[:, :20], np.inf)
        fp = rng.normal(size=(rows, knots, 3))
        want = np.stack([np.stack([np.interp(x[r], xp[r], fp[r, :, c]) for c in range(3)], -1) for r in range(rows)])
        assert np.array_equal(_interp_rows(x, xp, fp, _slopes_rows(xp, fp)), want)



def test_a_vehicle_out_of_reach_in_the_horizon_counts_in_the_end_state_risk() -> None:
    # a head-on cart: the robot passes it on one side, by default the right (keep right); a
    # second vehicle, too far for any candidate to reach within the horizon, comes down the
    # right-hand lane and would meet a robot there some 2 s after the horizon: the end-state
    # risk sees it (the robot holding its velocity from the horizon on), so the robot passes left
    from workcell_server.predict import predict_agents

    cart = MoverView(id="cart", t_s=0.0, x=4.0, y=0.0, vx=-0.3, vy=0.0, radius_m=0.3)
    late = MoverView(id="agv", t_s=0.0, x=6.4, y=-0.8, vx=-0.3, vy=0.0, radius_m=0.3)
    p = planner()
    pred = predict_agents([robot()], [cart, late], 0.0)
    assert pred.ids[1] == "agv"
    fx, fy = p._futures(pred, [cart, late])
    assert p._within_reach(np.array([0, 1]), pred, fx, fy, 0.0, 0.0, robot()).tolist() == [0]
    (alone,) = planner().decide([robot()], [cart], 0.0)
    assert alone.triggered and alone.subgoal is not None and alone.subgoal[1] < -0.1  # right
    (d,) = p.decide([robot()], [cart, late], 0.0)
    assert d.triggered and d.subgoal is not None and d.subgoal[1] > 0.1  # left


def test_a_patrol_learned_from_a_track_is_predicted_along_it() -> None:
    # a person shuttling across the robot's line, its route unknown: learned from its track
    # (workcell_server.patrol), it is predicted to turn back at the end, not to walk on
    from workcell_server.predict import predict_agents

    walker = MoverView(id="op", t_s=0.0, x=2.0, y=0.0, vx=0.0, vy=0.4, radius_m=0.25)
    shuttle = ObstacleSpec(id="op", radius_m=0.25, speed_mps=0.4, waypoints=((2.0, -0.8), (2.0, 0.8)),
                           repeat="patrol", route_known=True)
    p = planner()
    pred = predict_agents([robot()], [walker], 0.0)
    _, straight = p._futures(pred, [walker])
    _, along = p._futures(pred, [walker], {"op": shuttle})
    assert straight[0, -1] == pytest.approx(0.4 * p.st.horizon_s)  # 2.4 m on, past its end
    assert along[0].max() == pytest.approx(0.8) and along[0, -1] < along[0].max()  # it turned back


def test_a_track_seen_standing_is_kept_clear_of_by_the_margin_alone() -> None:
    # a person of unknown route stands 0.9 m beside the robot's line, 1.6 m on: the margin round a
    # track widens with time (it may start off), by 0.4 m at the most, and the robot's line comes
    # inside it; seen standing for a while (workcell_server.patrol), the person is kept clear of by
    # the margin alone (radii 0.49 m + 0.25 m), and the robot is left to its route
    person = MoverView(id="p", t_s=0.0, x=1.6, y=0.9, vx=0.0, vy=0.0, radius_m=0.24)
    (wary,) = planner().decide([robot()], [person], 0.0)
    (d,) = planner().decide([robot()], [person], 0.0, standing={"p"})
    assert wary.triggered and not d.triggered
    closer = MoverView(id="p", t_s=0.0, x=1.6, y=0.7, vx=0.0, vy=0.0, radius_m=0.24)
    (near,) = planner().decide([robot()], [closer], 0.0, standing={"p"})
    assert near.triggered  # inside the margin itself: advised all the same
