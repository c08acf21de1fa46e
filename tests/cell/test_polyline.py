"""Polyline arc length, point at s, direction and windowed projection on hand-made shapes."""

from __future__ import annotations

import math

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


def test_a_straight_route_is_projected_as_the_general_formula_does_to_the_last_bit() -> None:
    """project() of a one-segment polyline takes a path in Python floats: its numbers must stay the
    vectorized formula's (lockstep runs are compared byte for byte across versions)."""
    from cell.geometry import clamp

    def general(pts: np.ndarray, cum: np.ndarray, p: tuple, s_min: float, s_max: float) -> float:
        e = pts[1:] - pts[:-1]
        len_sq = np.einsum("ij,ij->i", e, e)
        u = np.einsum("ij,ij->i", np.asarray(p) - pts[:-1], e) / np.where(len_sq > 0.0, len_sq, 1.0)
        s = clamp(cum[:-1] + clamp(u, 0.0, 1.0) * np.sqrt(len_sq), max(0.0, s_min), min(float(cum[-1]), s_max))
        return float(s[0])

    rng = np.random.default_rng(3)
    for k in range(2000):
        pts = rng.normal(size=(2, 2)) * rng.uniform(0.01, 20.0)
        if k % 50 == 0:
            pts[1] = pts[0]  # a route of no length
        cum = cumulative_length(pts)
        p = tuple(rng.normal(size=2) * 10.0) if k % 3 else tuple(pts[k % 2])
        window = (rng.uniform(-1.0, 3.0), rng.uniform(0.0, 10.0)) if k % 4 == 0 else (0.0, math.inf)
        got, want = project(pts, cum, p, *window), general(pts, cum, p, *window)
        assert got == want and math.copysign(1.0, got) == math.copysign(1.0, want)
