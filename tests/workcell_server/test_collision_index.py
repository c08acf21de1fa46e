"""Collision index C(t) against hand-computed values and edge cases."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from workcell_server.collision_index import collision_index


def test_head_on_matches_hand_value() -> None:
    # |p|^2 / (p . (v_a - v_o)) = 16 / (4 * 0.5) = 8 s
    c = collision_index(np.array([[0.0, 4.0]]), np.array([[0.0, 0.3]]), np.array([[0.0, -0.2]]))
    assert np.allclose(c, [8.0])


def test_crossing_matches_hand_value() -> None:
    # p = (3, 3), v_a - v_o = (0, 0.3) - (-0.3, 0) = (0.3, 0.3): 18 / 1.8 = 10 s
    c = collision_index(np.array([[3.0, 3.0]]), np.array([[0.0, 0.3]]), np.array([[-0.3, 0.0]]))
    assert np.allclose(c, [10.0])


def test_oblique_uses_line_of_sight_component() -> None:
    # p = (1, 2), v_a = (0, 0.5), v_o = 0: 5 / 1.0 = 5 s
    c = collision_index(np.array([1.0, 2.0]), np.array([0.0, 0.5]), np.zeros(2))
    assert np.isclose(c, 5.0)


def test_receding_and_zero_closing_are_inf() -> None:
    p = np.array([[0.0, 4.0], [0.0, 4.0], [4.0, 0.0]])
    v_a = np.array([[0.0, -0.3], [0.0, 0.2], [0.0, 0.3]])  # away / same vel / perpendicular
    v_o = np.array([[0.0, 0.0], [0.0, 0.2], [0.0, 0.0]])
    assert np.all(np.isposinf(collision_index(p, v_a, v_o)))


def test_coincident_is_zero_not_nan() -> None:
    p = np.zeros((3, 2))
    v_a = np.array([[0.0, 0.3], [0.0, 0.0], [1.0, 1.0]])
    v_o = np.array([[0.0, -0.2], [0.0, 0.0], [1.0, 1.0]])
    c = collision_index(p, v_a, v_o)
    assert not np.any(np.isnan(c))
    assert np.all(c == 0.0)


def test_broadcasts_over_robot_and_mover_axes() -> None:
    rng = np.random.default_rng(3)
    p = rng.normal(size=(4, 6, 2))
    v_a = rng.normal(size=(4, 1, 2))
    v_o = rng.normal(size=(1, 6, 2))
    c = collision_index(p, v_a, v_o)
    assert c.shape == (4, 6)
    for r in range(4):
        for m in range(6):
            assert c[r, m] == collision_index(p[r, m], v_a[r, 0], v_o[0, m])


finite = st.floats(-1e3, 1e3, allow_nan=False, allow_infinity=False)


@settings(max_examples=200, deadline=None)
@given(
    arrays(np.float64, (5, 2), elements=finite),
    arrays(np.float64, (5, 2), elements=finite),
    arrays(np.float64, (5, 2), elements=finite),
)
def test_never_nan_and_non_negative(p: np.ndarray, v_a: np.ndarray, v_o: np.ndarray) -> None:
    c = collision_index(p, v_a, v_o)
    assert not np.any(np.isnan(c))
    assert np.all(c >= 0.0)
