"""Kohonen map: reproducible training, brute-force classification, error measures."""

from __future__ import annotations

import numpy as np
import pytest

from deploy.tuning.train_som import train
from robot_agent.config import load_config
from robot_agent.som import Som, grid_coords, topographic_error


@pytest.fixture(scope="module")
def schedule():
    return load_config().som.train


def test_same_seed_same_weights_different_seed_different(schedule) -> None:
    a = train(3, 4, 240, seed=11, schedule=schedule)
    b = train(3, 4, 240, seed=11, schedule=schedule)
    c = train(3, 4, 240, seed=12, schedule=schedule)
    assert np.array_equal(a.som.weights, b.som.weights)
    assert not np.allclose(a.som.weights, c.som.weights)
    assert a.som.weights.shape == (12, 16)
    assert 0.0 <= a.topographic_error <= 1.0 and a.quantization_error > 0.0


def test_classify_equals_brute_force_argmin() -> None:
    rng = np.random.default_rng(0)
    w = rng.uniform(0.03, 1.0, (35, 16))
    som = Som(w, 5, 7, max_range_m=5.0)
    x = rng.uniform(0.15, 5.0, (400, 16))
    brute = np.argmin(((x[:, None, :] / 5.0 - w[None]) ** 2).sum(-1), axis=1)
    assert np.array_equal(som.classify(x), brute)
    assert som.classify(x[7]) == brute[7]


def test_topographic_error_counts_non_neighbours() -> None:
    # 1x3 map with prototypes 0, 1, 2 on a line: a point between 0 and 2 but nearer 2 than 1
    w = np.array([[0.0], [10.0], [1.0]])
    x = np.array([[0.4], [9.0]])  # BMUs (0, 2): not neighbours; (1, 2): neighbours
    assert topographic_error(w, x, 1, 3) == pytest.approx(0.5)
    assert grid_coords(2, 3).tolist() == [[0, 0], [0, 1], [0, 2], [1, 0], [1, 1], [1, 2]]


def test_shipped_map_is_trained_for_default_sonar() -> None:
    from robot_agent.fuzzy_planner import FuzzyPlanner

    planner = FuzzyPlanner.from_package()
    assert planner.meta.sonar_count == 16 and planner.meta.seed == load_config().som.train.seed
    assert planner.pattern_safety.shape == (100, 7)
    with pytest.raises(ValueError, match="trained for 16 sonars"):
        FuzzyPlanner.from_package(sonar_count=12)
    with pytest.raises(ValueError, match="beams"):
        FuzzyPlanner.from_package(beam_width_rad=np.radians(40.0))
