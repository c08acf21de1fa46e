"""Routes through the cell for every robot, and the stall guard: the workcell's use of the layout.

The paper's workcell computer guides the robot "when it is confronted by a difficult situation
including the equilibrium state" because it knows the cell. Here it plans each robot's route over
the layout (``cell.routing``), sends it until the robot's report says it holds that version, and
watches the robot's progress along it: a robot that gains less than ``min_progress_m`` in
``window_s`` (a dither at a corner, a circle, a stop) while no avoidance advice is steering it is
stalled; the workcell re-plans from where the robot is and sends a detour subgoal on the new
route. One that gains less than that in ``traffic_s``, advised or not (held by the avoidance
behind a vehicle that patrols its aisle), is re-planned clear of the corridors of the known
patrols and loops and of the parking places, where there is such a route no longer than the route
left plus what the robot could have driven while it waited. Routes keep clear of where the known
one-way vehicles park, by the space-time planner's clearance where there is room. The space-time
planner re-plans a robot it finds pushed well off its route (``plan``). Pure logic, no bus: the
node turns the returned records into messages.

    routes = RouteManager(layout, RouteConfig())
    plans, detours = routes.update(t_s, robot_views)
"""

from __future__ import annotations

import logging
import math
from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from shapely.geometry import LineString, Polygon

from cell.polyline import cumulative_length, point_at, project
from cell.routing import Layout, NoRouteError, PlannedRoute, plan_route
from cell.scenario import ObstacleSpec, Scenario

log = logging.getLogger(__name__)


def check_routes(cell: Scenario, layout: Layout | None = None, margin_m: float = 0.0) -> None:
    """Every robot of ``cell`` has a route from its start to its goal.

    Raises:
        NoRouteError: One line naming the robot, its goal and the cell.
    """
    layout = layout or Layout.from_scenario(cell)
    for r in cell.robots:
        goal = r.goal_station or f"({r.goal[0]:g}, {r.goal[1]:g})"
        try:
            plan_route(layout, r.start, r.goal, r.radius_m, margin_m)
        except NoRouteError:
            raise NoRouteError(f"robot {r.id}: no route from its start ({r.start[0]:g}, {r.start[1]:g}) "
                               f"to its goal {goal} in {cell.name}") from None
    if not cell.jobs or not cell.robots:
        return
    r = max(cell.robots, key=lambda rb: rb.radius_m)  # the widest robot: where it passes, all do
    stations = {st.id: st.position for st in cell.stations}
    legs = dict.fromkeys([("start", j.from_station) for j in cell.jobs] + [(j.from_station, j.to_station) for j in cell.jobs])
    for a, b in legs:
        here = r.start if a == "start" else stations[a]
        try:
            plan_route(layout, here, stations[b], r.radius_m, margin_m)
        except NoRouteError:
            where = f"robot {r.id}'s start" if a == "start" else f"station {a}"
            raise NoRouteError(f"jobs: no route from {where} to station {b} in {cell.name}") from None


@dataclass(frozen=True)
class RouteConfig:
    """Route planning and stall guard parameters (SI)."""

    margin_m: float = 0.3  # [m] clearance added to the robot's radius when routing
    window_s: float = 8.0  # [s] progress window of the stall guard
    min_progress_m: float = 0.4  # [m] progress along the route expected per window
    detour_ahead_m: float = 1.5  # [m] the detour subgoal is this far along the new route
    detour_valid_s: float = 3.0  # [s] validity of a detour subgoal
    detour_speed_frac: float = 0.6  # advised speed of a detour, fraction of top speed
    goal_slack_m: float = 0.5  # [m] no stall guard this close to the goal
    # a robot that has gained less than min_progress_m for this long, advised or not (it may be
    # waiting for a vehicle patrolling its aisle), gets a route clear of where known vehicles patrol
    # and park, where there is one no longer than it could have driven while it waited
    traffic_s: float = 15.0
    # [m] kept from a parked vehicle beyond its radius: what the space-time planner keeps from any
    # vehicle, so no route takes a gap beside one that the planner will not drive (it would wait there)
    parked_clearance_m: float = 0.25


@dataclass(frozen=True)
class RobotSituation:
    """What the route guard needs of a robot's latest report."""

    id: str
    t_s: float  # [s] report time
    x: float  # [m]
    y: float  # [m]
    goal: tuple[float, float]  # [m]
    radius_m: float
    max_speed_mps: float
    route_version: int  # the version the robot holds (0 = none)
    advised: bool  # a collision-avoidance subgoal steers it now
    done: bool


@dataclass(frozen=True)
class RoutePlan:
    """One version of a robot's route."""

    robot_id: str
    version: int
    t_s: float  # [s] when it was planned
    goal: tuple[float, float]
    waypoints: tuple[tuple[float, float], ...]  # [m]
    reason: str  # plan | replan | stall

    @property
    def straight(self) -> bool:
        """Two points: the straight line to the goal, which the robot drives anyway (never sent)."""
        return len(self.waypoints) <= 2

    def as_dict(self) -> dict:
        return {"robot_id": self.robot_id, "version": self.version, "t_s": self.t_s, "reason": self.reason,
                "waypoints": [list(p) for p in self.waypoints]}


@dataclass(frozen=True)
class Detour:
    """A subgoal that takes a stalled robot along its new route."""

    robot_id: str
    x: float  # [m]
    y: float  # [m]
    advised_speed_mps: float
    valid_until_s: float  # [s]


@dataclass
class _Track:
    """The route guard's state for one robot."""

    plan: RoutePlan
    pts: np.ndarray
    cum: np.ndarray
    s_m: float = 0.0
    history: deque = field(default_factory=deque)  # (t, s) within the window
    quiet_until_s: float = -math.inf
    stale: bool = False  # something stopped on it: plan it again
    best_s: float = -math.inf  # [m] the farthest along the route it has been ...
    best_t: float = -math.inf  # [s] ... since this time, less min_progress_m (restarts at each traffic re-plan)
    moved_t: float = -math.inf  # [s] when it last gained min_progress_m along the route


class RouteManager:
    """Plans, re-plans and watches the route of every robot (see the module docstring)."""

    def __init__(self, layout: Layout, config: RouteConfig | None = None, parked: Layout | None = None,
                 patrols: Layout | None = None) -> None:
        self.layout = layout
        # the layout with the corridors where known vehicles patrol or loop (and their parking places)
        self.patrols = patrols
        self.config = config or RouteConfig()
        # the layout with the places where vehicles on known one-way routes end up parked: routes
        # keep clear of them where they can (a parked cart on a route corner blocks it for good)
        self.parked = parked
        self._tracks: dict[str, _Track] = {}
        self.plans: list[RoutePlan] = []  # every version planned, in order
        self.stalls: dict[str, int] = {}  # robot id -> stalls detected

    @classmethod
    def knowing(cls, layout: Layout, known: Sequence[ObstacleSpec], config: RouteConfig | None = None) -> RouteManager:
        """The route guard of a workcell that knows the routes of the ``known`` vehicles: routes
        keep clear of where the one-way ones park, and a route round the patrols of those too."""
        config = config or RouteConfig()
        parked = parking_layout(layout, known, config.parked_clearance_m)
        return cls(layout, config, parked=parked, patrols=patrol_layout(parked or layout, known))

    def plan(self, robot_id: str, start: tuple[float, float], goal: tuple[float, float], radius_m: float,
             t_s: float, reason: str = "plan", route: PlannedRoute | None = None) -> RoutePlan:
        """Plan (or re-plan) ``robot_id``'s route (or take ``route``, planned already); raises
        NoRouteError naming the robot and goal."""
        try:
            route = route or self.route_from(start, goal, radius_m)
        except NoRouteError as exc:
            raise NoRouteError(f"robot {robot_id}: {exc}") from None
        old = self._tracks.get(robot_id)
        plan = RoutePlan(robot_id, 1 if old is None else old.plan.version + 1, t_s, tuple(goal),
                         tuple((float(x), float(y)) for x, y in route.waypoints), reason)
        pts = np.asarray(plan.waypoints, dtype=np.float64)
        self._tracks[robot_id] = _Track(plan, pts, cumulative_length(pts))
        self.plans.append(plan)
        return plan

    def route_from(self, start: tuple[float, float], goal: tuple[float, float], radius_m: float) -> PlannedRoute:
        """The shortest route clear of the parking places too where there is one, else through
        the layout alone; raises NoRouteError."""
        if self.parked is not None:
            try:
                return plan_route(self.parked, start, goal, radius_m, self.config.margin_m)
            except NoRouteError:
                pass
        return plan_route(self.layout, start, goal, radius_m, self.config.margin_m)

    def block(self, what: str, x: float, y: float, radius_m: float, t_s: float) -> None:
        """Something stopped for good at (x, y) (a robot after a collision): routes keep round it
        from now on, and every route that passes it is planned again at the next update."""
        spot = Polygon(_octagon(x, y, radius_m))
        self.layout = Layout(self.layout.walls, (*self.layout.machines, spot))
        if self.parked is not None:
            self.parked = Layout(self.parked.walls, (*self.parked.machines, spot))
        if self.patrols is not None:
            self.patrols = Layout(self.patrols.walls, (*self.patrols.machines, spot))
        for track in self._tracks.values():
            if spot.distance(_segments(track.pts)) < radius_m + self.config.margin_m:
                track.stale = True
        log.info("t=%.1f s: %s stopped at (%.2f, %.2f): routes keep round it", t_s, what, x, y)

    def route_points(self, robot_id: str) -> np.ndarray | None:
        """The (N, 2) waypoints [m] of ``robot_id``'s current route, None before it has one."""
        track = self._tracks.get(robot_id)
        return None if track is None else track.pts

    def update(self, t_s: float, robots: list[RobotSituation]) -> tuple[list[RoutePlan], list[Detour]]:
        """One round: routes to (re)send (new or not yet held) and detours for stalled robots."""
        send: list[RoutePlan] = []
        detours: list[Detour] = []
        for r in robots:
            track = self._tracks.get(r.id)
            if track is not None and track.stale and not r.done:
                track.stale = False
                try:
                    self.plan(r.id, (r.x, r.y), r.goal, r.radius_m, t_s, reason="replan")
                except NoRouteError as exc:  # the stopped robot closes the way: keep the old route
                    log.warning("t=%.1f s: %s", t_s, exc)
                track = self._tracks[r.id]
            elif track is None or track.plan.goal != tuple(r.goal):
                track = self._tracks[r.id] = self._fresh(r, t_s)
            if not r.done:
                self._locate(track, r)
            route = self._round_patrols(track, r, t_s) if not r.done and self._in_traffic(track, r, t_s) else None
            if route is not None:
                self.plan(r.id, (r.x, r.y), r.goal, r.radius_m, t_s, reason="replan", route=route)
                track = self._tracks[r.id]
                self._locate(track, r)
                log.info("t=%.1f s: %s waits in traffic; routed clear of the patrols (version %d)",
                         t_s, r.id, track.plan.version)
            if not r.done and self._stalled(track, r, t_s):
                self.stalls[r.id] = self.stalls.get(r.id, 0) + 1
                self.plan(r.id, (r.x, r.y), r.goal, r.radius_m, t_s, reason="stall")
                track = self._tracks[r.id]
                track.quiet_until_s = t_s + self.config.window_s
                detours.append(self._detour(track, r, t_s))
                log.info("t=%.1f s: %s stalled; re-planned (version %d), detour", t_s, r.id, track.plan.version)
            if not r.done and not track.plan.straight and r.route_version < track.plan.version:
                send.append(track.plan)
        return send, detours

    def _in_traffic(self, track: _Track, r: RobotSituation, t_s: float) -> bool:
        """No progress along the route for ``traffic_s``, advised or not (and not near the goal);
        the clock starts again after each such look for a way round, taken or not."""
        if self.patrols is None or math.dist((r.x, r.y), r.goal) < self.config.goal_slack_m:
            return False
        if track.s_m > track.best_s + self.config.min_progress_m or track.best_t == -math.inf:
            track.best_s, track.best_t, track.moved_t = track.s_m, t_s, t_s
            return False
        if t_s - track.best_t < self.config.traffic_s:
            return False
        track.best_t = t_s
        return True

    def _round_patrols(self, track: _Track, r: RobotSituation, t_s: float) -> PlannedRoute | None:
        """A route clear of the patrols for a robot waiting in traffic, if there is one no longer
        than the route it has left plus what it could have driven at top speed while it waited
        (a way round the whole floor is worse than a short wait for the patrol to pass, and
        better than a long one)."""
        assert self.patrols is not None
        try:
            route = plan_route(self.patrols, (r.x, r.y), r.goal, r.radius_m, self.config.margin_m)
        except NoRouteError:
            return None
        left = float(track.cum[-1]) - track.s_m
        return route if route.length_m <= left + (t_s - track.moved_t) * r.max_speed_mps else None

    def _fresh(self, r: RobotSituation, t_s: float) -> _Track:
        self.plan(r.id, (r.x, r.y), r.goal, r.radius_m, t_s)
        return self._tracks[r.id]

    @staticmethod
    def _locate(track: _Track, r: RobotSituation) -> None:
        """Where the robot is along its route (``track.s_m``), near where it was: both guards read it."""
        track.s_m = project(track.pts, track.cum, (r.x, r.y), track.s_m - 1.0, track.s_m + 3.0)

    def _stalled(self, track: _Track, r: RobotSituation, t_s: float) -> bool:
        """Progress along the route over the window below the minimum (not near the goal, not
        while avoidance advice steers it, not right after a detour), from ``track.s_m``."""
        cfg = self.config
        track.history.append((t_s, track.s_m))
        while track.history and track.history[0][0] < t_s - cfg.window_s:
            track.history.popleft()
        near_goal = math.dist((r.x, r.y), r.goal) < cfg.goal_slack_m
        if r.advised or near_goal or t_s < track.quiet_until_s:
            track.history.clear()
            track.history.append((t_s, track.s_m))
            return False
        t0, s0 = track.history[0]
        return t_s - t0 >= cfg.window_s - 1e-9 and max(s for _, s in track.history) - s0 < cfg.min_progress_m

    def _detour(self, track: _Track, r: RobotSituation, t_s: float) -> Detour:
        cfg = self.config
        x, y = point_at(track.pts, track.cum, min(cfg.detour_ahead_m, float(track.cum[-1])))
        return Detour(r.id, x, y, cfg.detour_speed_frac * r.max_speed_mps, t_s + cfg.detour_valid_s)


def _octagon(x: float, y: float, radius_m: float) -> tuple[tuple[float, float], ...]:
    """An octagon that contains the disc of ``radius_m`` at (x, y)."""
    r = radius_m / math.cos(math.pi / 8)
    return tuple((x + r * math.cos(a), y + r * math.sin(a)) for a in np.arange(8) * math.pi / 4 + math.pi / 8)


def _segments(pts: np.ndarray) -> LineString:
    return LineString(pts) if len(pts) >= 2 else LineString([pts[0], pts[0]])


def patrol_layout(layout: Layout, known: Sequence[ObstacleSpec]) -> Layout | None:
    """``layout`` plus the corridor (the route grown by the vehicle's radius) of each vehicle on a
    known patrol or loop; None if there is none."""
    corridors = []
    for o in known:
        if o.waypoints is None or o.repeat == "once" or len(o.waypoints) < 2:
            continue
        pts = (*o.waypoints, o.waypoints[0]) if o.repeat == "loop" else o.waypoints  # a loop's closing leg
        corridors.append(LineString(pts).buffer(o.radius_m, cap_style="flat"))
    if not corridors:
        return None
    return Layout(layout.walls, (*layout.machines, *(c for c in corridors if isinstance(c, Polygon))))


def parking_layout(layout: Layout, known: Sequence[ObstacleSpec], clearance_m: float = 0.0) -> Layout | None:
    """``layout`` plus a block (an octagon of the vehicle's radius plus ``clearance_m``) where each
    vehicle on a known one-way route stops for good; None if there is none."""
    spots = []
    for o in known:
        if o.waypoints is None or o.repeat != "once":
            continue
        spots.append(_octagon(*o.waypoints[-1], o.radius_m + clearance_m))
    if not spots:
        return None
    return Layout(layout.walls, (*layout.machines, *(Polygon(p) for p in spots)))
