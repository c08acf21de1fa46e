"""The velocity-obstacle baseline: hand-computed contact times, the decision rule, closed loop."""

from __future__ import annotations

import math

import numpy as np
import pytest

from cell.scenario import load_scenario
from deploy.inprocess import run_inprocess
from workcell_server.config import WorkcellConfig
from workcell_server.main import main as workcell_main
from workcell_server.views import MoverView, RobotView
from workcell_server.vo import (
    VOConfig,
    VOPlanner,
    choose_velocity,
    in_velocity_obstacle,
    time_to_contact,
)


def test_time_to_contact_known_values() -> None:
    p = np.array([[4.0, 0.0], [4.0, 0.0], [4.0, 2.0], [0.5, 0.0], [4.0, 1.0], [4.0, 0.0]])
    v = np.array([[1.0, 0.0], [-1.0, 0.0], [1.0, 0.0], [0.0, 0.0], [1.0, 0.0], [0.0, 0.0]])
    t = time_to_contact(p, v, np.ones(len(p)))
    # head-on from 4 m at 1 m/s with R = 1 -> 3 s; receding; passing 2 m off; already inside;
    # grazing exactly at R = 1 at t = 4 s; no relative motion
    assert np.allclose(t, [3.0, np.inf, np.inf, 0.0, 4.0, np.inf])


def test_time_to_contact_matches_brute_force() -> None:
    rng = np.random.default_rng(3)
    p = rng.uniform(-5, 5, size=(300, 2))
    v = rng.uniform(-1, 1, size=(300, 2))
    radius = rng.uniform(0.3, 1.0, size=300)
    t = time_to_contact(p, v, radius)
    ts = np.linspace(0.0, 30.0, 30001)
    d = np.hypot(p[:, None, 0] - v[:, None, 0] * ts, p[:, None, 1] - v[:, None, 1] * ts)  # (N, T)
    inside = d <= radius[:, None]
    first = np.where(inside.any(axis=1), ts[inside.argmax(axis=1)], np.inf)
    hit = np.isfinite(first)
    assert np.array_equal(hit, np.isfinite(t) & (t <= 30.0))
    assert np.allclose(t[hit], first[hit], atol=2e-3)
    assert np.array_equal(in_velocity_obstacle(p, v, radius, 10.0), t <= 10.0)


def test_choose_velocity_takes_the_free_one_closest_to_preferred() -> None:
    cand = np.array([[1.0, 0.0], [0.9, 0.3], [0.9, -0.3], [0.0, 0.0], [0.7, 0.7]])
    p = np.array([[5.0, 0.0]])  # obstacle straight ahead, standing still, R = 1
    i, fallback, ttc = choose_velocity(cand, np.array([1.0, 0.0]), p, np.zeros((1, 2)), np.array([1.0]), 10.0)
    # (1, 0) hits after 4 s; (0.9, +-0.3) pass 5 sin(18.4 deg) = 1.58 m off -> free, equally close
    assert not fallback and i in (1, 2)
    assert ttc[0] == pytest.approx(4.0) and math.isinf(ttc[1])
    # standing still is free from static obstacles ...
    p_all = np.array([[2.0, 0.0], [1.5, 1.5], [1.5, -1.5]])
    i, fallback, _ = choose_velocity(cand, np.array([1.0, 0.0]), p_all, np.zeros((3, 2)), np.full(3, 1.2), 10.0)
    assert not fallback and i == 3
    # ... but not from a wall of oncoming ones: nothing is free, the latest first contact wins
    oncoming = np.tile([-0.5, 0.0], (3, 1))
    i, fallback, ttc = choose_velocity(cand, np.array([1.0, 0.0]), p_all, oncoming, np.full(3, 1.2), 10.0)
    assert fallback and np.all(ttc <= 10.0) and ttc[i] == ttc.max()
    assert ttc[3] == pytest.approx((2.0 - 1.2) / 0.5)  # standing still: the middle one arrives at 1.6 s


def robot(**kw) -> RobotView:
    base = {"id": "amr1", "t_s": 0.0, "x": 0.0, "y": 0.0, "theta": 0.0, "v": 0.4, "omega": 0.0, "goal": (10.0, 0.0),
            "max_speed_mps": 0.4, "max_turn_rate_radps": math.radians(100), "max_accel_mps2": 0.5, "radius_m": 0.25}
    return RobotView(**{**base, **kw})


def test_no_advice_when_the_preferred_velocity_is_free() -> None:
    planner = VOPlanner(WorkcellConfig(), dt_s=0.1)
    away = MoverView(id="o1", t_s=0.0, x=3.0, y=3.0, vx=0.0, vy=0.3, radius_m=0.3)  # beside, moving away
    (d,) = planner.decide([robot()], [away], t_effect_s=0.0)
    assert not d.triggered and d.subgoal is None and d.advised_speed_mps is None
    assert d.c_now["o1"] == pytest.approx(18.0 / 0.3)  # |p|^2 / p.(v_a - v_o), still reported


def test_head_on_gets_a_free_velocity_as_subgoal() -> None:
    cfg, vo = WorkcellConfig(), VOConfig(time_horizon_s=7.0, margin_m=0.1)
    planner = VOPlanner(cfg, dt_s=0.1, vo=vo)
    oncoming = MoverView(id="o1", t_s=0.0, x=3.5, y=0.0, vx=-0.3, vy=0.0, radius_m=0.3)
    (d,) = planner.decide([robot()], [oncoming], t_effect_s=0.0)
    assert d.triggered and d.target_id == "o1" and d.subgoal is not None
    assert d.c_now["o1"] == pytest.approx(3.5 / 0.7)  # the paper's index, reported as usual
    assert 0.0 <= d.advised_speed_mps <= 0.4 and d.valid_until_s == pytest.approx(cfg.valid_for_s)
    # one period reaches at most 10 deg of turn: the subgoal lies off the straight line ...
    assert abs(d.subgoal[1]) > 0.05
    # ... and the chosen velocity is outside the velocity obstacle, or the search fell back
    th = d.omega_radps * 0.1
    v = np.array([d.v_mps * math.cos(th), d.v_mps * math.sin(th)])
    inside = in_velocity_obstacle(np.array([3.5, 0.0]), v - np.array([-0.3, 0.0]), np.array(0.25 + 0.3 + 0.1), 7.0)
    assert d.fallback or not inside


def test_vo_avoids_head_on_in_closed_loop() -> None:
    scenario = load_scenario("head_on")
    vo = run_inprocess(scenario, planner="fuzzy", workcell_strategy="vo").summary
    assert vo.outcome == "reached" and not vo.collisions
    assert vo.interventions > 0  # the workcell had to act
    assert vo.subgoals_sent["amr1"] > 0


def test_cli_rejects_bad_vo_flags(capsys) -> None:
    assert workcell_main(["--strategy", "vo", "--vo-horizon", "-1"]) == 2
    assert "--vo-horizon" in capsys.readouterr().out
    with pytest.raises(SystemExit):
        workcell_main(["--strategy", "orca"])
