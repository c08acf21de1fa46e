"""Prediction along known routes: hand-computed cases and agreement with cell.motion."""

from __future__ import annotations

import numpy as np
import pytest

from cell.motion import obstacle_state
from cell.route_prediction import localize, predict
from cell.scenario import ObstacleSpec

# L-shaped route: 4 m along +x then 3 m along +y, at 0.5 m/s
L_ROUTE = ((0.0, 0.0), (4.0, 0.0), (4.0, 3.0))


def _spec(repeat: str, waypoints=L_ROUTE, speed_mps: float = 0.5) -> ObstacleSpec:
    return ObstacleSpec("agv", 0.4, speed_mps, waypoints=waypoints, repeat=repeat, route_known=True)


def test_patrol_reverses_at_the_end_onto_the_way_back() -> None:
    spec = _spec("patrol")
    # at (4, 2.5) going up: 0.5 m to the end, then 1.0 m back down within 3 s
    x, y, vx, vy = predict(spec, (4.0, 2.5), (0.0, 0.5), 3.0)
    assert (x, y, vx, vy) == pytest.approx((4.0, 2.0, 0.0, -0.5))


def test_patrol_direction_picks_the_pass() -> None:
    spec = _spec("patrol")  # cycle 14 m
    assert localize(spec, (2.0, 0.0), (0.5, 0.0)) == pytest.approx(2.0)
    assert localize(spec, (2.0, 0.0), (-0.5, 0.0)) == pytest.approx(12.0)
    # the way back passes the corner and turns west, then reverses at the start
    assert predict(spec, (4.0, 1.0), (0.0, -0.5), 4.0) == pytest.approx((3.0, 0.0, -0.5, 0.0))
    assert predict(spec, (1.0, 0.0), (-0.5, 0.0), 4.0) == pytest.approx((1.0, 0.0, 0.5, 0.0))


def test_corner_turning() -> None:
    x, y, vx, vy = predict(_spec("once"), (3.0, 0.0), (0.5, 0.0), 4.0)  # 1 m to the corner, 1 m up
    assert (x, y, vx, vy) == pytest.approx((4.0, 1.0, 0.0, 0.5))


def test_loop_wraps_round_to_the_first_waypoint() -> None:
    spec = _spec("loop")  # 4 + 3 + 5 = 12 m; the closing leg runs (4, 3) -> (0, 0)
    x, y, vx, vy = predict(spec, (2.0, 1.5), (-0.4, -0.3), 6.0)  # 2.5 m to (0, 0), then 0.5 m
    assert (x, y, vx, vy) == pytest.approx((0.5, 0.0, 0.5, 0.0))


def test_once_stops_at_the_end() -> None:
    spec = _spec("once")
    assert predict(spec, (4.0, 2.0), (0.0, 0.5), 10.0) == pytest.approx((4.0, 3.0, 0.0, 0.0))
    # a stopped vehicle at the end stays there
    assert localize(spec, (4.0, 3.0), (0.0, 0.0)) == pytest.approx(7.0)
    assert predict(spec, (4.0, 3.0), (0.0, 0.0), 5.0) == pytest.approx((4.0, 3.0, 0.0, 0.0))
    # a route that ends on its own first leg: stopped there is the end, not 2 m in
    closing = _spec("once", ((0.0, 0.0), (4.0, 0.0), (4.0, 2.0), (2.0, 2.0), (2.0, 0.0)))
    assert localize(closing, (2.0, 0.0), (0.0, 0.0)) == pytest.approx(10.0)


def test_vectorized_over_dt() -> None:
    spec = _spec("patrol")
    dts = np.linspace(0.0, 20.0, 41).reshape(41, 1)
    x, y, vx, vy = predict(spec, (1.0, 0.0), (0.5, 0.0), dts)
    assert x.shape == dts.shape
    for k in (0, 7, 13, 40):
        assert (x[k, 0], y[k, 0], vx[k, 0], vy[k, 0]) == predict(spec, (1.0, 0.0), (0.5, 0.0), float(dts[k, 0]))


ROUTES = {
    "patrol": _spec("patrol", ((0.0, 0.0), (4.0, 0.0), (4.0, 3.0), (1.0, 5.0)), 0.7),
    "loop": _spec("loop", ((1.0, 1.0), (6.0, 1.0), (6.0, 4.0), (2.0, 3.0)), 0.9),
    "once": _spec("once", ((0.0, 2.0), (3.0, 2.0), (3.0, -1.0), (5.0, -1.0)), 0.6),
}


@pytest.mark.parametrize("name", sorted(ROUTES))
def test_prediction_agrees_with_motion_from_the_true_state(name: str) -> None:
    spec = ROUTES[name]
    rng = np.random.default_rng(7)
    dts = np.linspace(0.0, 30.0, 61)  # long enough to pass corners, reversals, wraps, the end
    for t in rng.uniform(0.0, 40.0, size=25):
        x, y, vx, vy = obstacle_state(spec, float(t))
        got = np.column_stack(predict(spec, (x, y), (vx, vy), dts))
        want = np.array([obstacle_state(spec, float(t + dt)) for dt in dts])
        assert np.abs(got - want).max() < 1e-9


def test_swerved_track_localizes_to_the_nearest_point_with_its_direction() -> None:
    spec = _spec("patrol")
    # 0.6 m beside the first leg, heading back west and a little off: the way back, at x = 1.5
    assert localize(spec, (1.5, 0.6), (-0.45, 0.1)) == pytest.approx(14.0 - 1.5)
    # nearer to the second leg (0.4 m) than to the first (0.6 m), going north: the second leg
    assert localize(spec, (3.6, 0.6), (0.1, 0.5)) == pytest.approx(4.6)
    # the same place heading east: only the first leg agrees
    assert localize(spec, (3.6, 0.6), (0.5, 0.0)) == pytest.approx(3.6)


def test_a_known_straight_path_goes_on_along_its_heading() -> None:
    spec = ObstacleSpec("cv", 0.3, 0.5, start=(0.0, 0.0), heading_rad=np.pi / 2, route_known=True)
    # from the track (not the start), at the spec's speed and heading, whatever the track's velocity
    x, y, vx, vy = predict(spec, (1.0, 2.0), (0.1, 0.3), np.array([0.0, 2.0]))
    assert x == pytest.approx([1.0, 1.0]) and y == pytest.approx([2.0, 3.0])
    assert vx == pytest.approx([0.0, 0.0], abs=1e-12) and vy == pytest.approx([0.5, 0.5])
    assert predict(spec, obstacle_state(spec, 4.0)[:2], (0.0, 0.5), 4.0) == pytest.approx(obstacle_state(spec, 8.0))
    with pytest.raises(ValueError, match="cv"):  # no route to localize on
        localize(spec, (0.0, 0.0), (1.0, 0.0))
