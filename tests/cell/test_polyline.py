"""Polyline arc length, point at s, direction and windowed projection on hand-made shapes."""

from __future__ import annotations

import numpy as np
import pytest

from cell.polyline import cumulative_length, direction_at, point_at, points_at, project

L = np.array([[0.0, 0.0], [4.0, 0.0], [4.0, 3.0]])  # an L: 4 m east, then 3 m north


def test_cumulative_length_and_point_at() -> None:
    cum = cumulative_length(L)
    assert cum.tolist() == [0.0, 4.0, 7.0]
    assert point_at(L, cum, 2.0) == (2.0, 0.0)
    assert point_at(L, cum, 5.5) == (4.0, 1.5)
    assert point_at(L, cum, -1.0) == (0.0, 0.0) and point_at(L, cum, 99.0) == (4.0, 3.0)


def test_direction_skips_zero_length_segments() -> None:
    pts = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 0.0], [1.0, 2.0]])
    cum = cumulative_length(pts)
    assert direction_at(pts, cum, 0.5) == (1.0, 0.0)
    assert direction_at(pts, cum, 1.0) == (0.0, 1.0)


def test_project_nearest_and_within_a_window() -> None:
    cum = cumulative_length(L)
    assert project(L, cum, (3.0, 0.4)) == pytest.approx(3.0)
    assert project(L, cum, (4.5, 2.0)) == pytest.approx(6.0)
    # a U: the start and the end pass the same place; the window decides which pass is meant
    u = np.array([[0.0, 0.0], [3.0, 0.0], [3.0, 1.0], [0.0, 1.0]])
    cu = cumulative_length(u)
    assert project(u, cu, (1.0, 0.4)) == pytest.approx(1.0)
    assert project(u, cu, (1.0, 0.6), s_min=4.0) == pytest.approx(6.0)


def test_points_at_gives_the_same_numbers_as_point_at() -> None:
    # the vectorized form must not move a recorded trajectory by an ulp: ends, vertices, beyond
    # the ends, zero-length segments and a polyline of no length included
    rng = np.random.default_rng(1)
    for trial in range(300):
        n = int(rng.integers(1, 8))
        pts = rng.normal(size=(n, 2)) * 3
        if n > 2 and trial % 3 == 0:
            pts[1] = pts[2]
        if n >= 2 and trial % 7 == 0:
            pts[:] = pts[0]
        cum = cumulative_length(pts)
        s = np.concatenate([rng.uniform(-1.0, cum[-1] + 1.0, 20), cum, [0.0]])
        expected = np.array([point_at(pts, cum, float(x)) for x in s])
        assert np.array_equal(points_at(pts, cum, s), expected), trial
