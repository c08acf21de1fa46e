"""Sonar ray casting against hand-computed geometry and a scalar brute force."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from cell.geometry import sensor_angles
from cell.scenario import SonarSpec
from world_sim.sonar import add_noise, cast_ring, ray_distances

NO_CIRCLES = np.zeros((0, 3))
NO_SEGMENTS = np.zeros((0, 4))


def test_sensor_angles() -> None:
    a = sensor_angles(16)
    assert a[0] == 0.0
    assert np.allclose(np.diff(a), 2 * math.pi / 16)


def test_wall_ahead_reads_distance_from_rim() -> None:
    # robot at (1, 2) facing +y; wall y = 5 -> rim-to-wall 3 - 0.25
    wall = np.array([[-10.0, 5.0, 10.0, 5.0]])
    r = cast_ring(np.array([1.0, 2.0, math.pi / 2]), 0.25, SonarSpec(), wall, NO_CIRCLES)
    assert r[0] == pytest.approx(2.75)
    assert r[8] == SonarSpec().max_range_m  # facing away


def test_circle_at_bearing_hits_right_sensor() -> None:
    # circle r = 0.5 at 3 m, bearing 90 deg left of the heading -> sensor 4 of 16
    theta = 0.3
    bearing = theta + math.pi / 2
    circle = np.array([[3 * math.cos(bearing), 3 * math.sin(bearing), 0.5]])
    r = cast_ring(np.array([0.0, 0.0, theta]), 0.2, SonarSpec(), NO_SEGMENTS, circle)
    assert int(np.argmin(r)) == 4
    assert r[4] == pytest.approx(3.0 - 0.5 - 0.2)
    assert r[12] == SonarSpec().max_range_m


def test_no_hit_gives_max_range_and_clip_to_min() -> None:
    spec = SonarSpec(max_range_m=4.0, min_range_m=0.2)
    r = cast_ring(np.zeros(3), 0.25, spec, NO_SEGMENTS, NO_CIRCLES)
    assert np.all(r == 4.0)
    far = np.array([[10.0, -1.0, 10.0, 1.0]])  # beyond max range
    assert cast_ring(np.zeros(3), 0.25, spec, far, NO_CIRCLES)[0] == 4.0
    touching = np.array([[0.3, 0.0, 0.1]])  # overlaps the rim sensor
    assert cast_ring(np.zeros(3), 0.25, spec, NO_SEGMENTS, touching)[0] == 0.2


def test_ray_inside_circle_is_zero_and_empty_scene_inf() -> None:
    o = np.array([[0.0, 0.0], [5.0, 5.0]])
    d = np.array([[1.0, 0.0], [1.0, 0.0]])
    out = ray_distances(o, d, NO_SEGMENTS, np.array([[0.1, 0.0, 0.5]]))
    assert out[0] == 0.0 and out[1] == np.inf
    assert np.all(ray_distances(o, d, NO_SEGMENTS, NO_CIRCLES) == np.inf)


def _brute(o: np.ndarray, d: np.ndarray, segs: np.ndarray, circs: np.ndarray) -> np.ndarray:
    out = []
    for (ox, oy), (dx, dy) in zip(o, d, strict=True):
        best = math.inf
        for x1, y1, x2, y2 in segs:
            # solve o + t d = a + s (b - a) by Cramer's rule
            ex, ey = x2 - x1, y2 - y1
            det = -dx * ey + dy * ex
            if abs(det) < 1e-12:
                continue
            rx, ry = x1 - ox, y1 - oy
            t = (-rx * ey + ry * ex) / det
            s = (dx * ry - dy * rx) / det
            if t >= 0 and 0 <= s <= 1:
                best = min(best, t)
        for cx, cy, r in circs:
            if math.hypot(ox - cx, oy - cy) <= r:
                best = 0.0
                continue
            # closest approach along the ray
            along = (cx - ox) * dx + (cy - oy) * dy
            perp_sq = (cx - ox) ** 2 + (cy - oy) ** 2 - along**2
            if along < 0 or perp_sq > r * r:
                continue
            best = min(best, along - math.sqrt(r * r - perp_sq))
        out.append(best)
    return np.array(out)


coord = st.floats(-5, 5, allow_nan=False)


@settings(max_examples=150, deadline=None)
@given(
    st.lists(st.tuples(coord, coord, st.floats(-math.pi, math.pi)), min_size=1, max_size=6),
    st.lists(st.tuples(coord, coord, coord, coord), max_size=5),
    st.lists(st.tuples(coord, coord, st.floats(0.05, 2.0)), max_size=4),
)
def test_ray_distances_matches_brute_force(rays, segs, circs) -> None:
    o = np.array([(x, y) for x, y, _ in rays])
    d = np.array([(math.cos(a), math.sin(a)) for _, _, a in rays])
    seg = np.array(segs, dtype=float).reshape(-1, 4)
    cir = np.array(circs, dtype=float).reshape(-1, 3)
    # keep away from grazing cases where either answer is legitimately ambiguous
    for (ox, oy), (dx, dy) in zip(o, d, strict=True):
        for x1, y1, x2, y2 in seg:
            ex, ey = x2 - x1, y2 - y1
            n = math.hypot(ex, ey)
            assume(n > 1e-3 and abs(dx * ey - dy * ex) / n > 1e-3)
            for px, py in ((x1, y1), (x2, y2)):  # endpoints not right on the ray
                assume(abs((px - ox) * dy - (py - oy) * dx) > 1e-6)
        for cx, cy, r in cir:
            perp = abs((cx - ox) * dy - (cy - oy) * dx)
            assume(abs(perp - r) > 1e-6 and abs(math.hypot(cx - ox, cy - oy) - r) > 1e-6)
    got = ray_distances(o, d, seg, cir)
    want = _brute(o, d, seg, cir)
    assert np.array_equal(np.isinf(got), np.isinf(want))
    fin = np.isfinite(want)
    assert np.allclose(got[fin], want[fin], rtol=1e-7, atol=1e-7)


def test_add_noise_deterministic_and_bounded() -> None:
    spec = SonarSpec(noise_std_m=0.5, dropout=0.3)
    true = np.linspace(0.2, 4.9, 16)
    a = add_noise(true, spec, np.random.default_rng(3))
    b = add_noise(true, spec, np.random.default_rng(3))
    assert np.array_equal(a, b)
    assert np.all((a >= spec.min_range_m) & (a <= spec.max_range_m))
    assert not np.allclose(a, true)
    # the generator advances by the same amount whatever the readings are
    g1, g2 = np.random.default_rng(7), np.random.default_rng(7)
    add_noise(true, spec, g1)
    add_noise(np.full(16, 5.0), spec, g2)
    assert g1.random() == g2.random()


def test_dropout_one_returns_max_range() -> None:
    spec = SonarSpec(dropout=1.0)
    out = add_noise(np.full(16, 1.0), spec, np.random.default_rng(0))
    assert np.all(out == spec.max_range_m)
