"""WorkcellPlanner: trigger, least-speed-change search, paper cost, latency compensation."""

from __future__ import annotations

import math

import numpy as np
import pytest

from cell.geometry import arc_pose
from tests.workcell_server.views import mover, robot
from workcell_server.collision_index import collision_index
from workcell_server.config import WorkcellConfig
from workcell_server.planner import Choice, WorkcellPlanner, collision_trigger
from workcell_server.predict import predict_agents
from workcell_server.search import RobotArrays, agent_tracks, candidate_controls, search_controls

DT_S = 0.1


def test_not_triggered_above_threshold(config: WorkcellConfig) -> None:
    # head-on at 6 m closing 0.5 m/s -> C = 12 s > C_t = 8.5 s
    (d,) = WorkcellPlanner(config, DT_S).decide([robot()], [mover("o", 0.0, 6.0, 0, -0.2)], 0.0)
    assert not d.triggered and d.subgoal is None and d.c_next == {}
    assert d.target_id == "o" and math.isclose(d.c_now["o"], 12.0)


def test_receding_only_has_no_target(config: WorkcellConfig) -> None:
    (d,) = WorkcellPlanner(config, DT_S).decide([robot()], [mover("o", 0.0, -1.0, 0, -0.5)], 0.0)
    assert d.target_id is None and not d.triggered and math.isinf(d.c_now["o"])


def test_search_raises_ci_with_least_speed_change(config: WorkcellConfig) -> None:
    """Head-on at max speed: brute force over the same grid confirms the rule."""
    r = robot(v=0.3)
    obs = mover("o", 0.0, 3.0, 0.0, -0.2)
    (d,) = WorkcellPlanner(config, DT_S).decide([r], [obs], 0.0)
    assert d.triggered and not d.fallback
    c0 = 9.0 / 1.5  # 3^2 / (3 * 0.5)
    assert math.isclose(d.c_now["o"], c0)
    # reference: every grid control, its C_i(t+1), and the least |dv| among those raising C_i
    speeds = np.linspace(0.25, 0.3, config.speed_grid_size)
    turns = np.linspace(-1, 1, config.turn_grid_size) * r.max_turn_rate_radps
    raising = []
    for v in speeds:
        for w in turns:
            x1, y1, th1 = arc_pose(0.0, 0.0, math.pi / 2, v, w, DT_S)
            p = np.array([0.0 - x1, 3.0 - 0.02 - y1])
            c1 = float(collision_index(p, v * np.array([math.cos(th1), math.sin(th1)]), [0, -0.2]))
            if c1 > c0:
                raising.append((abs(v - 0.3), c1, v, w))
    min_dv = min(item[0] for item in raising)
    assert min_dv > 0.0  # at full speed no turn alone raises C within one period
    assert math.isclose(abs(d.v_mps - 0.3), min_dv, abs_tol=1e-12)
    assert d.c_next["o"] > c0
    # with only one threat the cost is the relative rise of C_i; the best among least |dv|
    best = max(c1 for dv, c1, _, _ in raising if math.isclose(dv, min_dv, abs_tol=1e-12))
    assert math.isclose(d.c_next["o"], best)
    assert math.isclose(d.cost, (best - c0) / c0)
    assert d.advised_speed_mps == d.v_mps and d.valid_until_s == pytest.approx(config.valid_for_s)


def test_cost_matches_hand_computation() -> None:
    """Robot chased from behind (target A) with a second threat B ahead.

    Grid: speeds {0.1, 0.3} (v = 0.2, a dt = 0.1), omega = 0 only. Only speeding up raises
    C_A, so the cost is (C_A' - C_A)/C_A + (C_B' - C_B)/C_B with hand values below.
    """
    cfg = WorkcellConfig(c_threshold_s=8.5, speed_grid_size=2, turn_grid_size=1)
    r = robot(v=0.2, amax=1.0)
    a = mover("A", 0.0, -2.0, 0.0, 0.5)  # C_A = 4 / (2 * 0.3) = 20/3 s
    b = mover("B", 0.0, 4.0, 0.0, -0.3)  # C_B = 16 / (4 * 0.5) = 8 s
    (d,) = WorkcellPlanner(cfg, DT_S).decide([r], [a, b], 0.0)
    assert d.triggered and d.target_id == "A"
    assert math.isclose(d.v_mps, 0.3) and d.omega_radps == 0.0
    # after 0.1 s at 0.3 m/s: robot y = 0.03, A at -1.95, B at 3.97
    c_a1 = 1.98 / 0.2  # distance 1.98 m, closing 0.5 - 0.3
    c_b1 = 3.94 / 0.6  # distance 3.94 m, closing 0.3 + 0.3  (< C_t: counts in the cost)
    assert math.isclose(d.c_next["A"], c_a1) and math.isclose(d.c_next["B"], c_b1)
    expected = (c_a1 - 20.0 / 3.0) / (20.0 / 3.0) + (c_b1 - 8.0) / 8.0
    assert math.isclose(d.cost, expected, rel_tol=1e-12)


def test_fallback_when_nothing_raises_ci() -> None:
    # one candidate (straight on at constant speed) cannot raise C head-on
    cfg = WorkcellConfig(c_threshold_s=8.5, speed_grid_size=1, turn_grid_size=1)
    (d,) = WorkcellPlanner(cfg, DT_S).decide([robot()], [mover("o", 0, 3.0, 0, -0.2)], 0.0)
    assert d.triggered and d.fallback and d.c_next["o"] < d.c_now["o"]


def test_other_robots_are_movers(config: WorkcellConfig) -> None:
    r1 = robot("r1", y=0.0, theta=math.pi / 2, v=0.3)
    r2 = robot("r2", y=3.0, theta=-math.pi / 2, v=0.2, goal=(0.0, -5.0))
    d1, d2 = WorkcellPlanner(config, DT_S).decide([r1, r2], [], 0.0)
    assert set(d1.c_now) == {"r2"} and set(d2.c_now) == {"r1"}
    assert math.isclose(d1.c_now["r2"], 6.0) and math.isclose(d2.c_now["r1"], 6.0)
    assert d1.triggered and d2.triggered and d1.target_id == "r2"


def test_subgoal_lies_along_next_heading_beyond_next_position() -> None:
    config = WorkcellConfig(c_threshold_s=8.5, subgoal_turn_lead_s=None)  # lead = one period
    r = robot(v=0.3)
    (d,) = WorkcellPlanner(config, DT_S).decide([r], [mover("o", 0.0, 3.0, 0, -0.2)], 0.0)
    x1, y1, th1 = arc_pose(0.0, 0.0, math.pi / 2, d.v_mps, d.omega_radps, DT_S)
    sx, sy = d.subgoal
    assert d.omega_radps != 0.0
    assert math.isclose(math.atan2(sy - y1, sx - x1), th1, abs_tol=1e-12)
    assert math.isclose(math.hypot(sx - x1, sy - y1), config.subgoal_lookahead_m)


@pytest.mark.parametrize("lead_s", [0.2, 1.0 / 3.0])
def test_subgoal_direction_leads_the_turn_by_the_configured_time(lead_s: float) -> None:
    """theta + omega * lead: a robot steering at gain 1/lead toward it turns at omega."""
    cfg = WorkcellConfig(c_threshold_s=8.5, subgoal_turn_lead_s=lead_s)
    (d,) = WorkcellPlanner(cfg, DT_S).decide([robot(v=0.3)], [mover("o", 0.0, 3.0, 0, -0.2)], 0.0)
    x1, y1, _ = arc_pose(0.0, 0.0, math.pi / 2, d.v_mps, d.omega_radps, DT_S)
    sx, sy = d.subgoal
    assert d.omega_radps != 0.0
    heading = math.pi / 2 + d.omega_radps * lead_s
    assert math.isclose(math.atan2(sy - y1, sx - x1), heading, abs_tol=1e-12)
    assert math.isclose(math.hypot(sx - x1, sy - y1), cfg.subgoal_lookahead_m)


def test_delayed_report_is_extrapolated(config: WorkcellConfig) -> None:
    """A robot and a mover reported 0.5 s before t_effect are moved to t_effect first."""
    t_eff = 10.0
    r_old = robot(x=0.0, y=0.0, theta=0.0, v=0.2, omega=0.4, t_s=t_eff - 0.5, goal=(5.0, 0.0))
    m_old = mover("o", 3.0, 0.0, -0.2, 0.0, t_s=t_eff - 0.5)
    (d,) = WorkcellPlanner(config, DT_S).decide([r_old], [m_old], t_eff)
    # hand extrapolation: arc of radius v/omega = 0.5 m turned by 0.2 rad; mover 0.1 m left
    rx, ry, th = 0.5 * math.sin(0.2), 0.5 * (1.0 - math.cos(0.2)), 0.2
    p = np.array([2.9 - rx, 0.0 - ry])
    expected = float(collision_index(p, [0.2 * math.cos(th), 0.2 * math.sin(th)], [-0.2, 0.0]))
    assert math.isclose(d.c_now["o"], expected, rel_tol=1e-12)
    assert math.isclose(d.data_age_s, 0.5) and math.isclose(d.mover_age_s["o"], 0.5)
    # the same situation reported fresh at t_eff gives the same decision
    r_new = robot(x=rx, y=ry, theta=th, v=0.2, omega=0.4, t_s=t_eff, goal=(5.0, 0.0))
    (d_new,) = WorkcellPlanner(config, DT_S).decide([r_new], [mover("o", 2.9, 0, -0.2, 0, t_eff)], t_eff)
    assert math.isclose(d.c_now["o"], d_new.c_now["o"], rel_tol=1e-9)
    assert math.isclose(d.v_mps, d_new.v_mps) and math.isclose(d.omega_radps, d_new.omega_radps)
    assert d_new.data_age_s == 0.0


def test_duplicate_ids_rejected(config: WorkcellConfig) -> None:
    with pytest.raises(ValueError, match="unique"):
        WorkcellPlanner(config, DT_S).decide([robot("x")], [mover("x", 0, 1, 0, 0)], 0.0)


def test_trigger_indices_by_hand() -> None:
    # robot at the origin heading +y at 0.3 m/s; m1 head-on 3 m ahead (C = 9 / 1.5 = 6 s),
    # m2 receding behind (inf); the robot's own column is inf
    pred = predict_agents([robot()], [mover("m1", 0.0, 3.0, 0, -0.2), mover("m2", 0.0, -2.0, 0, -0.5)], 0.0)
    trig = collision_trigger(pred, c_threshold_s=8.5)
    assert trig.c_now.shape == (1, 3)
    assert math.isclose(trig.c_now[0, 0], 6.0) and np.isinf(trig.c_now[0, 1:]).all()
    assert trig.target.tolist() == [0] and trig.triggered.tolist() == [True]
    assert not collision_trigger(pred, c_threshold_s=5.0).triggered[0]


def test_search_returns_typed_choices_matching_the_decision(config: WorkcellConfig) -> None:
    robots = [robot("r1"), robot("r2", x=5.0)]  # only r1 has a mover ahead
    movers = [mover("o", 0.0, 3.0, 0.0, -0.2)]
    planner = WorkcellPlanner(config, DT_S)
    pred = predict_agents(robots, movers, 0.0)
    choices = planner._choose(robots, pred, collision_trigger(pred, config.c_threshold_s))
    assert list(choices) == [0]
    ch = choices[0]
    assert isinstance(ch, Choice) and isinstance(ch.fallback, bool)
    assert len(ch.c_next) == 2 and len(ch.subgoal) == 2  # mover o and robot r2
    d1, d2 = WorkcellPlanner(config, DT_S).decide(robots, movers, 0.0)
    assert (d1.v_mps, d1.omega_radps, d1.cost, d1.fallback, d1.subgoal) == (
        ch.v_mps, ch.omega_radps, ch.cost, ch.fallback, ch.subgoal)
    assert d1.c_next == dict(zip(["o", "r2"], ch.c_next, strict=True))
    assert not d2.triggered and d2.c_next == {} and d2.subgoal is None


def test_search_result_shapes() -> None:
    cfg = WorkcellConfig(c_threshold_s=8.5)
    pred = predict_agents([robot("r1"), robot("r2", x=0.5, y=6.0, theta=-math.pi / 2)], [mover("o", 0, 3, 0, -0.2)], 0.0)
    trig = collision_trigger(pred, cfg.c_threshold_s)
    me = pred.robot_rows
    v_c, w_c = candidate_controls(pred.v[me], np.full(2, 0.3), np.full(2, 0.5), np.full(2, 1.7), DT_S, 5, 7)
    tracks = agent_tracks(pred.x, pred.y, pred.theta, pred.v, pred.omega, DT_S, cfg.horizon)
    params = WorkcellPlanner(cfg, DT_S)._params
    res = search_controls(RobotArrays(pred.x[me], pred.y[me], pred.theta[me], pred.v[me]), v_c, w_c, tracks,
                          trig.c_now, trig.target, me, params)
    assert v_c.shape == (2, 35) and res.c_next.shape == (2, 3)
    for f in (res.index, res.v_mps, res.omega_radps, res.cost, res.fallback, res.x_next, res.y_next, res.theta_next):
        assert f.shape == (2,)
    assert np.array_equal(res.v_mps, v_c[[0, 1], res.index]) and res.fallback.dtype == bool
