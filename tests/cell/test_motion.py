"""Obstacle motion at known times."""

from __future__ import annotations

import math

import numpy as np
import pytest

from cell.motion import obstacle_state, obstacle_states
from cell.scenario import ObstacleSpec


def _wp(repeat: str) -> ObstacleSpec:
    # L-shaped path: 4 m along +x then 3 m along +y, at 1 m/s
    return ObstacleSpec(
        "o", 0.3, 1.0, waypoints=((0.0, 0.0), (4.0, 0.0), (4.0, 3.0)), repeat=repeat
    )


def test_constant_velocity() -> None:
    spec = ObstacleSpec("o", 0.25, 0.2, start=(3.0, 5.0), heading_rad=math.radians(270))
    x, y, vx, vy = obstacle_state(spec, 9.8)
    assert (x, y) == pytest.approx((3.0, 5.0 - 1.96))
    assert (vx, vy) == pytest.approx((0.0, -0.2))


def test_once_stops_at_last_waypoint() -> None:
    assert obstacle_state(_wp("once"), 2.0) == pytest.approx((2.0, 0.0, 1.0, 0.0))
    assert obstacle_state(_wp("once"), 5.5) == pytest.approx((4.0, 1.5, 0.0, 1.0))
    assert obstacle_state(_wp("once"), 100.0) == pytest.approx((4.0, 3.0, 0.0, 0.0))


def test_loop_returns_to_first_waypoint() -> None:
    spec = _wp("loop")  # cycle 4 + 3 + 5 = 12 m
    assert obstacle_state(spec, 9.5) == pytest.approx((2.0, 1.5, -0.8, -0.6))
    assert obstacle_state(spec, 12.0 + 2.0) == pytest.approx((2.0, 0.0, 1.0, 0.0))


def test_patrol_goes_back_and_forth() -> None:
    spec = _wp("patrol")  # cycle 2 * 7 = 14 m
    assert obstacle_state(spec, 8.0) == pytest.approx((4.0, 2.0, 0.0, -1.0))
    assert obstacle_state(spec, 12.0) == pytest.approx((2.0, 0.0, -1.0, 0.0))
    assert obstacle_state(spec, 14.0 + 1.0) == pytest.approx((1.0, 0.0, 1.0, 0.0))


def test_vectorized_helper_matches() -> None:
    specs = [_wp("once"), _wp("loop"), _wp("patrol")]
    out = obstacle_states(specs, 7.25)
    assert out.shape == (3, 4)
    assert np.allclose(out, [obstacle_state(s, 7.25) for s in specs])
