"""Patrols learned from tracks: a shuttle is learned after two reversals and predicted as the
world moves it; a walker, a corner or a vehicle that leaves its line is not (or is forgotten).
A track that stays still for STANDING_S is standing until it moves."""

from __future__ import annotations

import math

import numpy as np
import pytest

from cell.motion import obstacle_state
from cell.route_prediction import predict
from cell.scenario import ObstacleSpec
from workcell_server.patrol import FORGET_S, STANDING_S, PatrolLearner

DT = 0.1
SHUTTLE = ObstacleSpec(id="op", radius_m=0.25, speed_mps=0.4, waypoints=((11.3, 4.3), (11.3, 5.9)),
                       repeat="patrol", kind="person")  # 4 s a leg, as shop_floor's operator


def watch(learner: PatrolLearner, spec: ObstacleSpec, t0: float, t1: float, track_id: str = "op") -> None:
    """Feed the learner ``spec``'s true track from t0 to t1 [s], one observation a tick."""
    for k in range(round(t0 / DT), round(t1 / DT) + 1):
        x, y, vx, vy = obstacle_state(spec, k * DT)
        learner.observe(track_id, k * DT, x, y, vx, vy, spec.radius_m)


def test_a_shuttle_is_learned_at_its_second_reversal_and_predicted_as_it_moves() -> None:
    learner = PatrolLearner()
    watch(learner, SHUTTLE, 0.0, 7.9)  # one reversal (at 4 s): one end known, no patrol yet
    assert learner.routes() == {}
    watch(learner, SHUTTLE, 8.0, 9.0)  # the second, at 8 s
    spec = learner.routes()["op"]
    assert spec.repeat == "patrol" and spec.speed_mps == pytest.approx(0.4)
    assert np.allclose(sorted(spec.waypoints), [(11.3, 4.3), (11.3, 5.9)], atol=0.05)
    # from a track seen walking towards an end, the prediction turns back there as the world does
    x, y, vx, vy = obstacle_state(SHUTTLE, 9.0)
    t = np.arange(1, 61) * DT
    px, py, _, _ = predict(spec, (x, y), (vx, vy), t)
    true = np.array([obstacle_state(SHUTTLE, 9.0 + dt)[:2] for dt in t])
    assert np.max(np.hypot(px - true[:, 0], py - true[:, 1])) < 0.1
    # a constant velocity would have it 1.4 m past the end by then
    assert abs(y + vy * t[-1] - true[-1, 1]) > 1.0


def test_later_reversals_keep_it_and_a_forgotten_track_starts_again() -> None:
    learner = PatrolLearner()
    watch(learner, SHUTTLE, 0.0, 30.0)
    assert "op" in learner.routes()
    watch(learner, SHUTTLE, 30.0 + FORGET_S + 1.0, 31.0 + FORGET_S + 1.0)  # unseen for longer than FORGET_S
    assert learner.routes() == {}


@pytest.mark.parametrize("spec", [
    ObstacleSpec(id="op", radius_m=0.25, speed_mps=0.4, start=(0.0, 0.0), heading_rad=0.3),  # straight on
    ObstacleSpec(id="op", radius_m=0.25, speed_mps=0.4, waypoints=((0.0, 0.0), (3.0, 0.0), (3.0, 3.0)),
                 repeat="once"),  # a corner, then it stops
    ObstacleSpec(id="op", radius_m=0.25, speed_mps=0.4, waypoints=((0.0, 0.0), (0.3, 0.0)),
                 repeat="patrol"),  # shorter than MIN_LEG_M: jitter, not a patrol
    ObstacleSpec(id="op", radius_m=0.25, speed_mps=0.4, waypoints=((0.0, 0.0), (2.0, 0.0), (2.0, 2.0), (0.0, 0.0)),
                 repeat="loop"),  # round a loop: turns, never back
])
def test_no_patrol_is_learned_of_what_does_not_go_back_and_forth(spec: ObstacleSpec) -> None:
    learner = PatrolLearner()
    watch(learner, spec, 0.0, 40.0)
    assert learner.routes() == {}


def test_a_patrol_is_forgotten_when_the_track_leaves_its_line_or_turns_elsewhere() -> None:
    learner = PatrolLearner()
    watch(learner, SHUTTLE, 0.0, 9.0)
    assert "op" in learner.routes()
    learner.observe("op", 9.1, 11.8, 4.9, 0.4, 0.0, 0.25)  # stepped 0.5 m off the line
    assert learner.routes() == {}
    learner = PatrolLearner()
    watch(learner, SHUTTLE, 0.0, 10.0)
    y = obstacle_state(SHUTTLE, 10.0)[1]  # walking up from 4.3, it turns back half way, at 5.1
    learner.observe("op", 10.1, 11.3, y - 0.04, 0.0, -0.4, 0.25)
    assert learner.routes() == {}


def test_tracks_are_learned_each_on_its_own() -> None:
    learner = PatrolLearner()
    other = ObstacleSpec(id="b", radius_m=0.3, speed_mps=0.5, waypoints=((0.0, 0.0), (3.0, 4.0)), repeat="patrol")
    for k in range(0, 250):
        for spec in (SHUTTLE, other):
            x, y, vx, vy = obstacle_state(spec, k * DT)
            learner.observe(spec.id, k * DT, x, y, vx, vy, spec.radius_m)
    routes = learner.routes()
    assert set(routes) == {"op", "b"}
    assert routes["b"].radius_m == 0.3 and routes["b"].speed_mps == pytest.approx(0.5)
    assert math.dist(*routes["b"].waypoints) == pytest.approx(5.0, abs=0.1)


def test_a_track_that_stays_still_is_standing_until_it_moves() -> None:
    # a person walks 2 m to a machine and stays there (a once route's end)
    person = ObstacleSpec(id="p", radius_m=0.24, speed_mps=0.5, waypoints=((0.0, 0.0), (2.0, 0.0)), repeat="once",
                          kind="person")
    learner = PatrolLearner()
    watch(learner, person, 0.0, 4.0, "p")  # there at 4 s
    assert learner.standing() == frozenset()
    watch(learner, person, 4.1, 4.0 + STANDING_S - 0.2, "p")
    assert learner.standing() == frozenset()  # still for less than STANDING_S: it may be pausing
    watch(learner, person, 4.0 + STANDING_S - 0.1, 4.0 + STANDING_S + 0.5, "p")
    assert learner.standing() == {"p"} and learner.routes() == {}
    learner.observe("p", 7.0, 2.05, 0.0, 0.5, 0.0, 0.24)  # off again
    assert learner.standing() == frozenset()
    learner.observe("p", 7.1, 2.05, 0.0, 0.0, 0.0, 0.24)  # and still again: the clock starts again
    assert learner.standing() == frozenset()
    learner.observe("p", 7.1 + FORGET_S + 1.0, 2.05, 0.0, 0.0, 0.0, 0.24)  # unseen for long: forgotten, then fresh
    assert learner.standing() == frozenset()
