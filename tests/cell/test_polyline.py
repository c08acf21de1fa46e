"""Polyline arc length, point at s, direction and windowed projection on hand-made shapes."""

from __future__ import annotations

import numpy as np
import pytest

from cell.polyline import cumulative_length, direction_at, point_at, project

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
