"""Latency compensation shared by both workcell planners: hand-computed extrapolation."""

from __future__ import annotations

import math

import numpy as np
import pytest

from tests.workcell_server.views import mover, robot
from workcell_server.config import WorkcellConfig
from workcell_server.planner import WorkcellPlanner
from workcell_server.predict import predict_agents
from workcell_server.vo import VOPlanner


def test_robot_arc_and_mover_line_by_hand() -> None:
    # robot reported 0.5 s early at v = 0.2 m/s, omega = 0.4 rad/s: arc of radius 0.5 m turned
    # by 0.2 rad; mover reported 0.25 s early at (-0.2, 0.4) m/s; effect at t = 10 s
    r = robot("r1", x=1.0, y=2.0, theta=0.0, v=0.2, omega=0.4, t_s=9.5)
    m = mover("m1", 3.0, 0.0, -0.2, 0.4, t_s=9.75)
    pred = predict_agents([r], [m], 10.0)
    assert pred.ids == ("m1", "r1") and pred.n_movers == 1
    assert np.array_equal(pred.robot_rows, [1])
    expected_x = [3.0 - 0.05, 1.0 + 0.5 * math.sin(0.2)]
    expected_y = [0.1, 2.0 + 0.5 * (1.0 - math.cos(0.2))]
    assert np.allclose(pred.x, expected_x, rtol=0, atol=1e-12)
    assert np.allclose(pred.y, expected_y, rtol=0, atol=1e-12)
    assert np.allclose(pred.theta, [math.atan2(0.4, -0.2), 0.2], rtol=0, atol=1e-12)
    assert np.allclose(pred.v, [math.hypot(0.2, 0.4), 0.2]) and np.array_equal(pred.omega, [0.0, 0.4])
    assert np.allclose(pred.vx, [-0.2, 0.2 * math.cos(0.2)]) and np.allclose(pred.vy, [0.4, 0.2 * math.sin(0.2)])
    assert np.array_equal(pred.radius_m, [0.25, 0.25]) and np.allclose(pred.age_s, [0.25, 0.5])


def test_no_movers_and_fresh_reports_stay_put() -> None:
    r = robot("r1", x=1.0, y=2.0, theta=0.3, v=0.2, omega=0.4, t_s=4.0)
    pred = predict_agents([r], [], 4.0)
    assert pred.n_movers == 0 and pred.x.shape == (1,)
    assert (pred.x[0], pred.y[0], pred.theta[0], pred.age_s[0]) == (1.0, 2.0, 0.3, 0.0)


def test_duplicate_ids_rejected() -> None:
    with pytest.raises(ValueError, match="unique"):
        predict_agents([robot("x")], [mover("x", 0.0, 1.0, 0.0, 0.0)], 0.0)


def test_both_planners_report_the_same_ages_and_indices_of_stale_data() -> None:
    robots = [robot("r1", y=0.0, v=0.3, omega=0.1, t_s=1.8), robot("r2", x=2.0, y=4.0, theta=-1.2, t_s=1.9)]
    movers = [mover("m1", 0.5, 3.0, 0.0, -0.2, t_s=1.7)]
    cfg = WorkcellConfig(c_threshold_s=8.5)
    paper = WorkcellPlanner(cfg, 0.1).decide(robots, movers, 2.0)
    vo = VOPlanner(cfg, 0.1).decide(robots, movers, 2.0)
    for a, b in zip(paper, vo, strict=True):
        assert a.data_age_s == b.data_age_s and a.mover_age_s == b.mover_age_s
        assert a.c_now.keys() == b.c_now.keys()
        assert np.allclose(list(a.c_now.values()), list(b.c_now.values()), rtol=1e-12)
