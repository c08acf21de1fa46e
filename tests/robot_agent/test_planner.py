"""Planner facade behaviour and config validation."""

from __future__ import annotations

import math

import numpy as np
import pytest
import yaml

from cell.scenario import SonarSpec
from robot_agent.config import ConfigError, default_config_path, load_config, parse_config
from robot_agent.fuzzy_planner import FuzzyPlanner
from world_sim.sonar import cast_ring

SPEC = SonarSpec()
V_MAX = 0.3  # [m/s]
W_MAX = math.radians(100.0)  # [rad/s]


@pytest.fixture(scope="module")
def planner() -> FuzzyPlanner:
    return FuzzyPlanner.from_package()


def _ranges(segments: np.ndarray) -> np.ndarray:
    return cast_ring(np.zeros(3), 0.25, SPEC, segments, np.zeros((0, 3)))


def test_open_space_full_speed_straight(planner: FuzzyPlanner) -> None:
    out = planner.step(np.full(16, 5.0), (1.0, 2.0, 0.5), (1.0 + 8 * math.cos(0.5),
                       2.0 + 8 * math.sin(0.5)), V_MAX, W_MAX)
    assert out.v_mps == pytest.approx(V_MAX)
    assert abs(out.omega_radps) < 1e-9 and abs(out.steer_rad) < 1e-9


def test_wall_dead_ahead_low_middle_safety_and_turn(planner: FuzzyPlanner) -> None:
    wall = np.array([[0.8, -5.0, 0.8, 5.0]])  # 0.55 m ahead of the rim
    out = planner.step(_ranges(wall), (0.0, 0.0, 0.0), (6.0, 0.0), V_MAX, W_MAX)
    middle, outer = out.safety[2:5], out.safety[[0, 6]]
    # The outer sectors (free along the wall) stay safer than the middle, though the
    # pass-through bound caps them by the partly blocked sectors in between.
    assert middle.max() < 0.35 and outer.max() > middle.max() + 0.15
    assert abs(out.steer_rad) > math.radians(10.0) and abs(out.omega_radps) > math.radians(20.0)
    assert out.v_mps < 0.5 * V_MAX
    # An oblique wall nearer on the right sends the robot left, away from it.
    oblique = np.array([[0.3, -2.0, 2.5, 5.0]])
    out = planner.step(_ranges(oblique), (0.0, 0.0, 0.0), (6.0, 0.0), V_MAX, W_MAX)
    assert out.steer_rad > math.radians(10.0) and out.omega_radps > 0.0


def _planner_with(base: FuzzyPlanner, **safety) -> FuzzyPlanner:
    """The shipped config with ``safety`` overrides, on ``base``'s map (loaded once)."""
    data = _raw()
    data["safety"].update(safety)
    return FuzzyPlanner(parse_config(data), base.som, base.meta)


def test_blocked_front_is_passed_on_the_more_open_side(planner: FuzzyPlanner) -> None:
    # A wall 0.55 m ahead that ends just right of the heading, open on the right: the
    # front-right sonars see past its end, so the robot turns right, against the shipped
    # tie_break_side (left); mirrored, it turns left.
    baffle = np.array([[0.8, -0.2, 0.8, 5.0]])
    out = planner.step(_ranges(baffle), (0.0, 0.0, 0.0), (6.0, 0.0), V_MAX, W_MAX)
    assert out.steer_rad < -math.radians(20.0) and out.omega_radps < 0.0
    open_right = out.steer_rad
    mirrored = baffle * np.array([1.0, -1.0, 1.0, -1.0])
    out = planner.step(_ranges(mirrored), (0.0, 0.0, 0.0), (6.0, 0.0), V_MAX, W_MAX)
    assert out.steer_rad > math.radians(20.0)
    # A symmetric wall is a tie: passed on tie_break_side, whichever that is.
    wall = _ranges(np.array([[0.8, -5.0, 0.8, 5.0]]))
    assert planner.step(wall, (0.0, 0.0, 0.0), (6.0, 0.0), V_MAX, W_MAX).steer_rad > 0.1
    right = _planner_with(planner, tie_break_side="right")
    assert right.step(wall, (0.0, 0.0, 0.0), (6.0, 0.0), V_MAX, W_MAX).steer_rad < -0.1
    # Span 0 is the fixed side: the open right no longer decides, its sectors yield.
    fixed = _planner_with(planner, tie_break_open_span_m=0.0)
    assert fixed._pass_left(_ranges(baffle)) == 1.0 and planner._pass_left(_ranges(baffle)) == 0.0
    assert (fixed.step(_ranges(baffle), (0.0, 0.0, 0.0), (6.0, 0.0), V_MAX, W_MAX).steer_rad
            > open_right + math.radians(20.0))


def test_pass_through_bound(planner: FuzzyPlanner) -> None:
    rng = np.random.default_rng(3)
    slack = planner.cfg.safety.pass_slack
    unbounded = _planner_with(planner, pass_slack=1.0, tie_break=0.0)
    bounded = _planner_with(planner, tie_break=0.0)
    for _ in range(200):
        r = rng.uniform(0.15, 5.0, 16)
        t = bounded.sector_depths(r)[2]
        raw = unbounded.sector_depths(r)[2]
        assert np.all(t <= raw + 1e-12) and t[3] == raw[3]
        for m in range(7):
            toward = range(m, 4) if m < 3 else range(3, m + 1)
            bound = min(raw[j] + slack * abs(j - m) for j in toward)
            assert t[m] == pytest.approx(min(raw[m], bound))


def test_output_limits_and_caps(planner: FuzzyPlanner) -> None:
    rng = np.random.default_rng(1)
    for _ in range(300):
        r = rng.uniform(0.15, 5.0, 16)
        pose = tuple(rng.uniform(-3, 3, 3))
        target = tuple(rng.uniform(-6, 6, 2))
        cap = float(rng.uniform(0.0, 0.4))
        out = planner.step(r, pose, target, V_MAX, W_MAX, speed_cap_mps=cap)
        assert 0.0 <= out.v_mps <= min(V_MAX, cap) + 1e-12
        assert abs(out.omega_radps) <= W_MAX + 1e-12
        assert 0 <= out.pattern < 100 and out.safety.shape == (7,)


def test_slows_near_goal(planner: FuzzyPlanner) -> None:
    far = planner.step(np.full(16, 5.0), (0.0, 0.0, 0.0), (3.0, 0.0), V_MAX, W_MAX)
    near = planner.step(np.full(16, 5.0), (0.0, 0.0, 0.0), (0.05, 0.0), V_MAX, W_MAX)
    advised = planner.step(np.full(16, 5.0), (0.0, 0.0, 0.0), (3.0, 0.0), V_MAX, W_MAX,
                           goal_distance_m=0.05)
    assert far.v_mps == pytest.approx(V_MAX)
    assert near.v_mps < 0.5 * V_MAX and advised.v_mps < 0.5 * V_MAX


def _raw() -> dict:
    return yaml.safe_load(default_config_path().read_text(encoding="utf-8"))


def test_shipped_config_loads() -> None:
    cfg = load_config()
    assert len(cfg.inference.rules) == 7 and len(cfg.inference.rules[0]) == 7


@pytest.mark.parametrize(
    ("path", "value", "message"),
    [
        (("inference", "rules", 3, 2), 9, "planner.yaml: inference.rules[3][2]: must be in 0..6"),
        (("inference", "weights", 1, 4), 1.5, "planner.yaml: inference.weights[1][4]:"),
        (("safety", "terms", 1, "mf"), [1.0, 0.0, 2.0, 3.0], "safety.terms[1].mf: must satisfy"),
        (("sectors", "live_blend"), -0.1, "planner.yaml: sectors.live_blend:"),
        (("som", "rows"), 0, "planner.yaml: som.rows:"),
        (("output", "vertices_deg"), [0.0, 1.0], "output.vertices_deg: must have 7 entries"),
        (("speed", "bogus"), 1.0, "planner.yaml: speed.bogus:"),
        (("safety", "pass_slack"), 1.2, "planner.yaml: safety.pass_slack:"),
        (("safety", "tie_break_open_span_m"), -1.0, "planner.yaml: safety.tie_break_open_span_m:"),
    ],
)
def test_config_errors_name_the_field(path: tuple, value: object, message: str) -> None:
    data = _raw()
    cur = data
    for key in path[:-1]:
        cur = cur[key]
    cur[path[-1]] = value
    with pytest.raises(ConfigError) as err:
        parse_config(data, source="planner.yaml")
    assert message in str(err.value)


def test_missing_file_names_it(tmp_path) -> None:
    with pytest.raises(ConfigError, match="nope.yaml"):
        load_config(tmp_path / "nope.yaml")


def _circle_goal(v_of, t_s: float = 30.0) -> float:
    """A unicycle turning towards a goal 0.31 m abeam (3 rad/s per rad of bearing, up to 100 deg/s),
    at the speed v_of(d, bearing) gives; the closest it comes to the goal [m] in ``t_s``."""
    x, y, th, w_max, dt = 0.0, 0.0, 0.0, math.radians(100.0), 0.1
    goal, closest = (0.0, 0.31), math.inf
    for _ in range(round(t_s / dt)):
        d = math.hypot(goal[0] - x, goal[1] - y)
        closest = min(closest, d)
        bearing = (math.atan2(goal[1] - y, goal[0] - x) - th + math.pi) % (2 * math.pi) - math.pi
        w = max(-w_max, min(w_max, 3.0 * bearing))
        v = v_of(d, bearing)
        x, y, th = x + v * math.cos(th) * dt, y + v * math.sin(th) * dt, th + w * dt
    return closest


def test_the_turning_reach_law_keeps_a_robot_from_circling_its_goal() -> None:
    from robot_agent.speed import turn_reach_speed

    # at 0.46 m/s a goal abeam 0.31 m off lies inside the turning circle: the robot goes round it
    assert _circle_goal(lambda d, b: 0.46) > 0.15
    capped = _circle_goal(lambda d, b: min(0.46, turn_reach_speed(d, b, math.radians(100.0))))
    assert capped < 0.05
    assert turn_reach_speed(1.0, 0.0, 1.0) == math.inf  # straight ahead: no limit
    assert turn_reach_speed(1.0, math.pi, 1.0) == turn_reach_speed(1.0, 0.5 * math.pi, 1.0) == 0.5
    assert turn_reach_speed(1.0, math.radians(30.0), 1.0) == pytest.approx(1.0)  # R = d / (2 sin 30 deg) = d
