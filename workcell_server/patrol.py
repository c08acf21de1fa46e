"""Patrols learned from tracks: a vehicle whose route the workcell does not know, seen going back
and forth along one line, is predicted to go on doing so.

A person shuttling between two machines across an aisle is, to a constant-velocity prediction,
a walker who goes on for ever the way it goes now: a robot waits for it to pass, crosses behind
it, and is met when it turns back. Here a track's motion is cut into legs at its reversals (its
heading turns by more than ``REVERSAL_DEG`` from one moving observation to the next). Two reversals
in a row at least ``MIN_LEG_M`` apart, with the leg between them straight (no observation of it
farther than ``LINE_TOL_M`` off the line through them), make a patrol between those two points at
the leg's mean speed, given to the planner as a route (``ObstacleSpec``, ``repeat="patrol"``).
A later reversal within ``END_TOL_M`` of an end moves that end there; one anywhere else, an
observation farther than ``LINE_TOL_M`` off the line or ``END_TOL_M`` beyond an end, or a track not
seen for ``FORGET_S`` forgets the patrol, and learning starts again from there. The space-time
planner takes a learned patrol as it takes a known route: its margin round the vehicle does not
widen with time (widened, as round a track that may turn or stop, it kept a robot waiting for
gaps it could have crossed: ``shop_floor`` 1.59 x its lower bound clean, a timeout at 200 ms).

A track seen slower than ``MOVING_MPS`` for ``STANDING_S`` on end is *standing* (``standing()``):
a person who has walked to a machine and stays there, a cart left in an aisle. The planner takes it
to stand, its margin not widening with time either: widened by up to 0.4 m, as round a track that
may start off any moment, a person standing 0.4 m from a machine closed the 1.6 m aisle beside it
for good (fms 31, 248: the robot waited to the timeout). It is no longer standing once it moves.

    learner = PatrolLearner()
    learner.observe("operator", t_s, x, y, vx, vy, radius_m)   # every track, as it comes
    spec = learner.routes().get("operator")                     # ObstacleSpec or None
    "operator" in learner.standing()                            # stood still for STANDING_S
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from cell.scenario import ObstacleSpec

__all__ = ["PatrolLearner"]

REVERSAL_DEG = 135.0  # [deg] a heading change this large between two observations is a reversal
MOVING_MPS = 0.05  # [m/s] slower than this a track has no heading (it neither starts nor ends a leg)
MIN_LEG_M = 0.5  # [m] shorter back-and-forth is no patrol (jitter, a vehicle manoeuvring)
LINE_TOL_M = 0.3  # [m] how far off the line between its ends a patrol's track may be
END_TOL_M = 0.4  # [m] how far a reversal may be from an end and still be at it
FORGET_S = 5.0  # [s] a track not seen for this long starts learning again
STANDING_S = 2.0  # [s] slower than MOVING_MPS for this long, a track is standing
MAX_LEG_POINTS = 4000  # observations kept of one leg (a leg longer than this is no patrol: learning restarts)

_COS_REVERSAL = math.cos(math.radians(REVERSAL_DEG))


@dataclass
class _State:
    t_s: float
    heading: tuple[float, float] | None = None  # unit vector of the last moving observation
    leg: list[tuple[float, float]] = field(default_factory=list)  # positions since the last reversal
    leg_speed: list[float] = field(default_factory=list)  # speeds of its moving observations
    ends: list[tuple[float, float]] = field(default_factory=list)  # the last reversal points (at most 2)
    spec: ObstacleSpec | None = None  # the learned patrol
    still_since: float | None = None  # [s] since when it has been seen slower than MOVING_MPS (None: moving)


class PatrolLearner:
    """Learns, per track id, a patrol from the track's reversals (see the module docstring)."""

    def __init__(self) -> None:
        self._tracks: dict[str, _State] = {}

    def observe(self, track_id: str, t_s: float, x: float, y: float, vx: float, vy: float, radius_m: float) -> None:
        """One observation of a track (time [s], position [m], velocity [m/s], radius [m])."""
        s = self._tracks.get(track_id)
        if s is None or t_s - s.t_s > FORGET_S or t_s < s.t_s:
            s = self._tracks[track_id] = _State(t_s)
        s.t_s = t_s
        if s.spec is not None and not _on_patrol(s.spec, x, y):
            s.spec, s.ends = None, []
        speed = math.hypot(vx, vy)
        if speed < MOVING_MPS:
            s.still_since = t_s if s.still_since is None else s.still_since
        else:
            s.still_since = None
            heading = (vx / speed, vy / speed)
            if s.heading is not None and heading[0] * s.heading[0] + heading[1] * s.heading[1] < _COS_REVERSAL:
                self._reversal(track_id, s, radius_m)
                s.leg, s.leg_speed = [], []
            s.heading = heading
            s.leg_speed.append(speed)
        s.leg.append((x, y))
        if len(s.leg) > MAX_LEG_POINTS:
            s.leg, s.leg_speed, s.ends, s.spec = s.leg[-1:], [], [], None

    def routes(self) -> dict[str, ObstacleSpec]:
        """Track id -> its learned patrol, for the tracks that have one now."""
        return {tid: s.spec for tid, s in self._tracks.items() if s.spec is not None}

    def standing(self) -> frozenset[str]:
        """The ids of the tracks standing now: seen slower than MOVING_MPS for STANDING_S on end."""
        return frozenset(tid for tid, s in self._tracks.items()
                         if s.still_since is not None and s.t_s - s.still_since >= STANDING_S)

    @staticmethod
    def _reversal(track_id: str, s: _State, radius_m: float) -> None:
        """The leg just ended: its farthest point along the heading is where the track turned."""
        assert s.heading is not None
        if not s.leg:
            return
        hx, hy = s.heading
        turn = max(s.leg, key=lambda p: p[0] * hx + p[1] * hy)
        if s.spec is not None:
            a, b = s.spec.waypoints  # type: ignore[misc]
            if math.dist(turn, a) <= END_TOL_M:
                a = turn
            elif math.dist(turn, b) <= END_TOL_M:
                b = turn
            else:
                s.spec, s.ends = None, [turn]
                return
            s.spec = _patrol(track_id, a, b, s.spec.speed_mps, radius_m)
            return
        s.ends = (s.ends + [turn])[-2:]
        if len(s.ends) < 2 or not s.leg_speed:
            return
        a, b = s.ends
        if math.dist(a, b) >= MIN_LEG_M and all(_off_line(a, b, p) <= LINE_TOL_M for p in s.leg):
            s.spec = _patrol(track_id, a, b, sum(s.leg_speed) / len(s.leg_speed), radius_m)


def _patrol(track_id: str, a: tuple[float, float], b: tuple[float, float], speed_mps: float,
            radius_m: float) -> ObstacleSpec:
    return ObstacleSpec(id=track_id, radius_m=radius_m, speed_mps=speed_mps, waypoints=(a, b), repeat="patrol",
                        route_known=True)


def _off_line(a: tuple[float, float], b: tuple[float, float], p: tuple[float, float]) -> float:
    """[m] distance of ``p`` from the line through ``a`` and ``b`` (a != b)."""
    ex, ey = b[0] - a[0], b[1] - a[1]
    return abs(ex * (p[1] - a[1]) - ey * (p[0] - a[0])) / math.hypot(ex, ey)


def _on_patrol(spec: ObstacleSpec, x: float, y: float) -> bool:
    """Whether ``(x, y)`` is within the tolerances of the patrol's segment."""
    a, b = spec.waypoints  # type: ignore[misc]
    length = math.dist(a, b)
    along = ((b[0] - a[0]) * (x - a[0]) + (b[1] - a[1]) * (y - a[1])) / length
    return _off_line(a, b, (x, y)) <= LINE_TOL_M and -END_TOL_M <= along <= length + END_TOL_M
