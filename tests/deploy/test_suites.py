"""The random suite: deterministic from the seed, valid, obstacles aimed at the robot's path."""

from __future__ import annotations

import numpy as np
import pytest

from cell.motion import obstacle_state
from cell.scenario import load_scenario, scenario_from_dict
from deploy.suites import AREA_M, generate_suite, is_suite, random_scenario, suite_size, write_suite


def test_same_index_same_scenario_and_suites_are_prefixes() -> None:
    assert random_scenario(7) == random_scenario(7)
    assert random_scenario(7) != random_scenario(8)
    assert generate_suite("random-5") == generate_suite("random-12")[:5]
    assert random_scenario(7, root_seed=1) != random_scenario(7)


def test_suite_names() -> None:
    assert is_suite("random-200") and not is_suite("table1") and not is_suite("random-")
    assert suite_size("random-3") == 3
    with pytest.raises(ValueError, match="random-N"):
        suite_size("random-0")


def _segment_distance(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    ab = b - a
    t = np.clip((p - a) @ ab / (ab @ ab), 0.0, 1.0)
    return np.hypot(*(p - (a + t[:, None] * ab)).T)


def test_scenarios_are_valid_and_obstacles_cross_the_straight_path() -> None:
    counts = set()
    for s in generate_suite("random-40"):
        (robot,) = s.robots
        start, goal = np.array(robot.start), np.array(robot.goal)
        assert 7.0 - 0.01 <= np.linalg.norm(goal - start) <= 9.0 + 0.01
        assert np.all((start >= 0) & (start <= AREA_M)) and np.all((goal >= 0) & (goal <= AREA_M))
        assert 1 <= len(s.obstacles) <= 8
        counts.add(len(s.obstacles))
        ts = np.arange(0.0, s.duration_s, s.dt_s)
        for o in s.obstacles:
            path = np.array([obstacle_state(o, t)[:2] for t in ts])
            # every obstacle's centre passes over the robot's straight path at some time
            assert _segment_distance(path, start, goal).min() < 0.05, (s.name, o.id)
            assert np.linalg.norm(path[0] - start) >= 1.2  # nothing starts on top of the robot
        for wall in s.walls:  # clutter stands beside the path, not on it
            assert _segment_distance(np.array(wall), start, goal).min() > 0.8
    assert len(counts) >= 5  # the obstacle count varies


def test_written_yaml_loads_back_to_the_same_scenario(tmp_path) -> None:
    paths = write_suite("random-3", tmp_path)
    assert [p.name for p in paths] == ["random-0000.yaml", "random-0001.yaml", "random-0002.yaml"]
    for i, p in enumerate(paths):
        assert p.parent == tmp_path / "scenarios"
        assert load_scenario(p) == scenario_from_dict(random_scenario(i))
    before = [p.stat().st_mtime_ns for p in paths]
    write_suite("random-3", tmp_path)  # a resumed sweep finds the very same files
    assert [p.stat().st_mtime_ns for p in paths] == before
