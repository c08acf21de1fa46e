"""Planner facade behaviour and config validation."""

from __future__ import annotations

import math

import numpy as np
import pytest
import yaml

from robot_agent.config import ConfigError, default_config_path, load_config, parse_config
from robot_agent.fuzzy_planner import FuzzyPlanner
from world_sim.scenario import SonarSpec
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
    assert middle.max() < 0.35 and outer.max() > 0.5
    assert abs(out.steer_rad) > math.radians(10.0) and abs(out.omega_radps) > math.radians(20.0)
    assert out.v_mps < 0.5 * V_MAX
    # An oblique wall nearer on the right sends the robot left, away from it.
    oblique = np.array([[0.3, -2.0, 2.5, 5.0]])
    out = planner.step(_ranges(oblique), (0.0, 0.0, 0.0), (6.0, 0.0), V_MAX, W_MAX)
    assert out.steer_rad > math.radians(10.0) and out.omega_radps > 0.0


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
