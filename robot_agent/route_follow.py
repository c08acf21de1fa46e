"""Following a held route onboard: progress along it and the look-ahead point to steer at.

The workcell sends a route through the aisles (``protocol.messages.Route``); the agent keeps the
newest version and, every tick, projects its position onto the route within a window around its
last progress (so a route that passes the same place twice is not confused) and steers at the
point ``lookahead_m`` further along, on the last leg too (steering at the goal from a look-ahead
before the last corner would cut that corner, where a machine may stand), and at the goal itself
once it is within the look-ahead. Where the route bends between the robot and that point, the
point is drawn back until the straight line to it passes each corner it skips within
``CORNER_CUT_M`` (the route keeps its margin from the machines at its corners; a line that cuts
a corner by more takes the robot into that margin, where its sonar avoidance swings it one way
and the other along the machine). The sonar avoidance stays in charge of safety; this only
replaces the direction to the target. Pure numpy, no bus.

    f = RouteFollower.of(route_msg, lookahead_m=1.2)
    (tx, ty), remaining_m = f.target(x, y)
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from cell.geometry import segments_points_distances
from cell.polyline import cumulative_length, point_at, points_at, project

BACKTRACK_M = 0.5  # [m] progress may fall back this far (pushed back by avoidance)
WINDOW_M = 3.0  # [m] progress searched this far ahead of the last one
CORNER_CUT_M = 0.2  # [m] the line to the look-ahead point passes every route corner it skips this close at most
CARROT_SAMPLES = 16  # look-ahead points tried between the first corner skipped and the full look-ahead


@dataclass
class RouteFollower:
    """One route version being followed."""

    version: int
    waypoints: np.ndarray  # (N, 2) [m], start first, goal last
    valid_from_s: float  # [s] sim time from which it steers
    lookahead_m: float  # [m]
    goal: tuple[float, float] | None = None  # [m] the goal it was planned to (the Route's)
    cum: np.ndarray = field(init=False)  # (N,) arc length [m]
    s_m: float = field(init=False, default=0.0)  # [m] progress along the route

    def __post_init__(self) -> None:
        self.waypoints = np.asarray(self.waypoints, dtype=np.float64).reshape(-1, 2)
        self.cum = cumulative_length(self.waypoints)

    @classmethod
    def of(cls, route, lookahead_m: float) -> RouteFollower:  # noqa: ANN001 - a protocol Route
        """From a ``Route`` message."""
        return cls(route.version, np.array(route.waypoints, dtype=np.float64), route.valid_from, lookahead_m,
                   (float(route.goal[0]), float(route.goal[1])))

    def leads_to(self, goal: tuple[float, float], tol_m: float = 1e-6) -> bool:
        """Whether the route was planned to ``goal`` (a route to an earlier goal is not followed)."""
        end = self.goal if self.goal is not None else (float(self.waypoints[-1, 0]), float(self.waypoints[-1, 1]))
        return abs(end[0] - goal[0]) <= tol_m and abs(end[1] - goal[1]) <= tol_m

    @property
    def length_m(self) -> float:
        return float(self.cum[-1])

    def target(self, x: float, y: float) -> tuple[tuple[float, float], float]:
        """Update the progress from position (x, y) [m]; return the point to steer at and the
        route length left to the goal [m]."""
        self.s_m = project(self.waypoints, self.cum, (x, y), self.s_m - BACKTRACK_M, self.s_m + WINDOW_M)
        ahead = self._ahead(x, y, self.s_m + self.lookahead_m)
        goal = (float(self.waypoints[-1, 0]), float(self.waypoints[-1, 1]))
        # never less than the straight line: a robot pushed off the route beside its end projects
        # onto the end, and a goal law fed 0 m would stop it short of the goal for good
        remaining = max(self.length_m - self.s_m, float(np.hypot(goal[0] - x, goal[1] - y)))
        return point_at(self.waypoints, self.cum, ahead), remaining  # the goal itself from the end on

    def _ahead(self, x: float, y: float, full: float) -> float:
        """The arc length [m] of the point to steer at: ``full`` unless the line from (x, y) to it
        would pass a corner of the route between here and there farther than ``CORNER_CUT_M``
        inside it; then the farthest point short of ``full`` whose line keeps to that (the first
        such corner itself at the nearest). The route keeps its margin from the machines at its
        corners, so a line that cuts one by more takes the robot into that margin, and onto the
        machine's corner if by more than the margin."""
        corners = np.flatnonzero((self.cum > self.s_m) & (self.cum < full))
        corners = corners[(corners > 0) & (corners < len(self.cum) - 1)]
        if not corners.size:
            return full
        s = np.linspace(float(self.cum[corners[0]]), full, CARROT_SAMPLES + 1)  # (S,) ascending
        lines = np.empty((len(s), 4))  # (S, 4) from here to each point tried
        lines[:, 0], lines[:, 1] = x, y
        lines[:, 2:] = points_at(self.waypoints, self.cum, s)
        w = self.waypoints[corners]  # (C, 2)
        gap = segments_points_distances(lines, w[:, 0], w[:, 1])  # (S, C)
        skipped = self.cum[corners][None, :] < s[:, None]  # a corner counts once the point is past it
        ok = np.flatnonzero(~(skipped & (gap > CORNER_CUT_M)).any(axis=1))
        return float(s[ok[-1]])  # s[0] (the first corner) skips none
