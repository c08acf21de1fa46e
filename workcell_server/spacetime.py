"""Space-time planning along the route: the workcell lets a vehicle pass instead of turning away.

A path-velocity search in the manner of sampling MPC, vectorized over candidates x horizon steps
x vehicles. Every candidate keeps to the robot's route (the workcell's, or the straight line to
the goal) with a lateral offset (pull aside, keep to one side of the aisle) and a speed profile
(go on, slow down, wait; or pull over to the offset and wait there); it is rolled out over
``horizon_s`` with the robot's acceleration limit along its offset's way (the offset reached
smoothly, corners of the route rounded as a path at that offset goes round them, the robot's own
speed throughout), and checked against every other agent's predicted future (a known route
followed along it, corners and patrol reversals included, or a patrol learned from its track; a
track at constant velocity, its margin widening with time, but not once it has been seen standing
for a while) with the true radii plus a clearance margin, and against the walls
and machines. The cost is the progress lost, the offset and the speed change, a penalty that is
larger the sooner a candidate touches something, and the end state's risk against every vehicle,
also those beyond the horizon's reach. When the nominal candidate (on the route, top speed) is
clear the robot is left to follow its route; otherwise the best candidate becomes a subgoal on
its path with its speed as the advised speed. A robot pushed well off its route gets a fresh one
from where it is, which becomes its route; what a candidate would meet after it has arrived at
the goal does not count where arriving ends the robot's run (``arrival_m``). Where every
candidate comes inside the margin, an escape search off the route (``workcell_server.escape``: a
time-expanded grid flood, into a side aisle or back into a bay) gives the way when it finds one
clear of everyone (not one that sends a robot at over half its top speed back the way it came:
it would stop to turn round, and the next round drop the way); the next rounds keep that way
while the robot is on it and it stays clear, or, when no clear way is found, while it touches
nobody and comes inside the margins no sooner than the best candidate. Where even the best
candidate touches someone, the search looks again with half the margin, the tracks' widening
left out, and that way is taken if the robot, following it as the unicycle it is (turning first
where the way sets off across its heading), touches nobody; else (the candidates keep to the
route's direction, which a robot facing the other way must first turn round for) arcs from the
robot's own heading (a speed and a turn rate held for a while, then a stop) give the way that
touches nobody, if one does.

Why this method: the paper's index sees one step ahead and ignores radii and walls, so it can
only turn away; velocity obstacles with a horizon know radii but not the aisle; a full
state-time lattice is more than an aisle needs. Along a known route the question is mostly
*when* and *on which side*, which a small (offset x speed) sample answers exactly over a few
seconds, in a millisecond or two per robot (``benchmarks/bench_workcell.py``).

    planner = SpacetimePlanner(load_workcell_config(), 0.1, SpacetimeConfig(), routes, known_routes)
    decisions = planner.decide(robot_views, mover_views, t_effect_s=12.3)
"""

from __future__ import annotations

import bisect
import math
from collections.abc import Collection, Sequence
from dataclasses import dataclass
from functools import cached_property
from typing import Literal, NamedTuple

import numpy as np
import shapely
from pydantic import BaseModel, ConfigDict, Field

from cell.geometry import clamp
from cell.plan_follow import track_plan
from cell.polyline import cumulative_length, project
from cell.route_prediction import predict as predict_along_route
from cell.routing import NoRouteError
from cell.scenario import ObstacleSpec
from workcell_server.collision_index import collision_index_xy
from workcell_server.config import WorkcellConfig
from workcell_server.escape import WALL_SLACK_M, EscapeSearch
from workcell_server.predict import Prediction, predict_agents
from workcell_server.routes import RouteManager
from workcell_server.views import Decision, MoverView, PlanAdvice, RobotView
from workcell_server.vo import time_to_contact_xy

NEVER_S = math.inf
WAY_SAMPLES = 64  # points a candidate's way is sampled at (about 0.1 m apart at 0.5 m/s over 6 s)
WAY_SLACK = 2.5  # the ways run on this many lateral offsets beyond the farthest a robot drives (corners)
KEEP_ON_WAY_M = 0.3  # [m] a robot this close to where its escape way wants it now is still on it
KEEP_MOVING_MPS = 0.1  # [m/s] ... unless, faster than this, it drives away from where the way goes in the next second
# a fresh escape way is not taken for a robot seen faster than this fraction of its top speed that
# it asks to go back the way it came: it would stop to turn round, and the way would be dropped the
# next round for the same reason (above); the best candidate then stands
NO_WAY_BACK_FRAC = 0.5
# where even the best candidate touches someone (the candidates keep to the route's direction,
# which a robot facing the other way cannot take at once): arcs from the robot's own heading, a
# speed (of the top speed) and a turn rate (of the top rate) held for a while, then a stop
ARC_SPEED_FRACS = (0.25, 0.5, 1.0)
ARC_TURN_FRACS = (-1.0, -0.5, 0.0, 0.5, 1.0)  # + = left
ARC_HOLD_S = (0.6, 1.2, 2.0)  # [s]
ARC_SUBSTEPS = 4  # integration steps per roll-out step
START_BLEND_M = 1.0  # [m] over this much driving a way moves from the robot onto its offset line
_LEFT = np.array([-1.0, 1.0])  # a direction (dx, dy) reversed times this is its left normal (-dy, dx)
_ARANGE_WAY = np.arange(WAY_SAMPLES, dtype=np.float64)  # 0, 1, ... WAY_SAMPLES - 1
MIN_MITRE = 0.03  # 1 + cos of a corner's turn below which it is taken for a U-turn (no meeting point)


class SpacetimeConfig(BaseModel):
    """Parameters of the space-time search (SI)."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    horizon_s: float = Field(6.0, gt=0.0)  # [s] roll-out length
    step_s: float = Field(0.2, gt=0.0)  # [s] roll-out step
    offsets_m: tuple[float, ...] = (-1.2, -0.8, -0.5, -0.25, 0.0, 0.25, 0.5, 0.8, 1.2)  # [m] lateral, + = left
    speed_fracs: tuple[float, ...] = (1.0, 0.75, 0.5, 0.25, 0.0)  # of the top speed
    pull_over: bool = True  # for each offset also: drive there at the top speed fraction, then stop and wait
    margin_m: float = Field(0.25, ge=0.0)  # [m] kept between boundaries, robot and vehicle
    wall_margin_m: float = Field(0.05, ge=0.0)  # [m] kept from walls and machines
    lateral_slope: float = Field(1.2, gt=0.0)  # lateral offset change per metre of progress (about 50 deg)
    lookahead_m: float = Field(1.0, gt=0.0)  # [m] the subgoal is this far along the candidate
    valid_s: float = Field(1.0, gt=0.0)  # [s] validity of a subgoal (re-sent while needed)
    w_offset: float = Field(0.3, ge=0.0)  # cost per metre of offset
    w_speed: float = Field(0.2, ge=0.0)  # cost per unit of speed-fraction change
    w_contact: float = Field(100.0, ge=0.0)  # cost of a contact at once (less the later it comes)
    w_near: float = Field(40.0, ge=0.0)  # cost of coming inside the margin at once (less the later it comes)
    w_depth: float = Field(20.0, ge=0.0)  # cost per metre-second of penetration, weighted to the sooner
    w_switch: float = Field(1.0, ge=0.0)  # cost of passing on the other side than last chosen
    w_left: float = Field(0.3, ge=0.0)  # cost per metre of offset to the left: keep right, as traffic does
    # ... and much more where the first one met is another robot: both then keep right, a rule each
    # follows without the other's plan (plans cross over a delayed link; sides chosen each on its
    # own flip from round to round and meet)
    w_left_robot: float = Field(10.0, ge=0.0)
    spread_mps: float = Field(0.1, ge=0.0)  # [m/s] growth of the margin of a vehicle without a known route
    spread_of_speed: float = Field(0.5, ge=0.0)  # ... plus this fraction of its speed per second
    spread_max_m: float = Field(0.4, ge=0.0)  # [m] ... up to this much
    terminal_s: float = Field(4.0, ge=0.0)  # [s] at the horizon, a contact sooner than this at constant
    w_terminal: float = Field(10.0, ge=0.0)  # velocities still costs (waiting is only safe if it stays so)
    off_route_m: float = Field(0.6, gt=0.0)  # [m] farther off its route, a robot's candidates start a fresh one
    send_plan: bool = True  # send the chosen candidate as a time-stamped plan with the subgoal
    # where a plan starts: at the next tick, from the reports moved on along their arcs to it, the
    # robot reading the plan at its own time once it arrives ("next_tick": over a 200 ms link
    # about 0.3 s from the report); or at its expected arrival over the link, from the reports
    # moved on to that ("arrival": about 0.5 s). Its validity runs from the arrival either way.
    # Over 200 ms next_tick halves the collisions on fms 0-399 (README)
    plan_from: Literal["arrival", "next_tick"] = "next_tick"
    escape: bool = True  # where every candidate comes inside the margin, try the escape search
    escape_wall_margin_m: float = Field(0.15, ge=0.0)  # [m] its way keeps this from walls and machines
    # where it finds no way, it looks again keeping this fraction of the margin from everyone (the
    # tracks' widening left out) and the wall margin from walls, when even the best candidate
    # touches someone: that way is taken if the robot, following it as a unicycle
    # (cell.plan_follow.track_plan), touches nobody (None: no second look)
    escape_relaxed_frac: float | None = Field(0.5, ge=0.0, le=1.0)
    # [m] a way off the candidates that comes closer to someone than both radii and this is taken
    # to touch them (the escape way held from round to round, the arcs from the robot's heading,
    # the relaxed way as the robot would drive it): the robot drives such a way to within a few
    # centimetres, not to the millimetre (its report's age over the link, its turn onto the way,
    # its sonar monitor stopping it short of a wall), so one that misses by a centimetre is a
    # collision all the same (fms 506 and 589 at 200 ms: the robot 2-10 cm short of a way that
    # waited beside a vehicle's lane, touched by 3-15 mm). The candidates' own touch keeps the
    # true radii. Off (0) by default: at 0.03 fms 0-599 collided in 4 runs of 1,200 against 6, but
    # a way that misses by less is then dropped even where the one sent instead is a sure hit
    # (README, the table of tried changes)
    touch_slack_m: float = Field(0.0, ge=0.0)


def _goes_back(robot: RobotView, t: np.ndarray, pts: np.ndarray) -> bool:
    """Whether the way ``pts`` (N, 2) at times ``t`` (N,) [s from now, increasing] goes, from now
    to a second from now, against the robot's heading."""
    dx = float(np.interp(1.0, t, pts[:, 0]) - np.interp(0.0, t, pts[:, 0]))
    dy = float(np.interp(1.0, t, pts[:, 1]) - np.interp(0.0, t, pts[:, 1]))
    return dx * math.cos(robot.theta) + dy * math.sin(robot.theta) < 0.0


class _Kept(NamedTuple):
    """The escape way of the round before, from now on (N, 2), and when it first comes inside the
    margins and first touches [s] (inf: never)."""

    way: np.ndarray
    first: float
    hard: float


@dataclass(frozen=True)
class _Path:
    """A robot's route as arrays: points (P, 2), arc length (P,), unit directions (P-1, 2)."""

    pts: np.ndarray
    cum: np.ndarray
    dirs: np.ndarray

    @cached_property
    def corners(self) -> list[tuple[float, float, float, np.ndarray, np.ndarray]]:
        """Each turn of the route but a near U-turn: (arc length there, trim per metre of offset
        tan(turn / 2), cross product of the directions (> 0: a left turn, its inside on the left),
        the vertex (2,), the offset lines' meeting point per metre of offset (2,))."""
        out = []
        for j in range(1, len(self.pts) - 1):
            d1, d2 = self.dirs[j - 1], self.dirs[j]
            cos_turn = float(d1 @ d2)
            cross = float(d1[0] * d2[1] - d1[1] * d2[0])
            if abs(cross) < 1e-9 or 1.0 + cos_turn < MIN_MITRE:  # straight on, or nearly a U-turn
                continue
            half = math.tan(0.5 * math.acos(max(-1.0, min(1.0, cos_turn))))
            n1, n2 = np.array([-d1[1], d1[0]]), np.array([-d2[1], d2[0]])
            out.append((float(self.cum[j]), half, cross, self.pts[j], (n1 + n2) / (1.0 + cos_turn)))
        return out

    @cached_property
    def slopes(self) -> np.ndarray:
        """(P-1, 2) change of x and y per metre of arc length along each segment (nan on one of no
        length): the slopes ``np.interp`` takes, so that ``at`` gives its numbers exactly."""
        return _slopes_rows(self.cum[None, :], self.pts[None])[0]

    @cached_property
    def normals(self) -> np.ndarray:
        """(P-1, 2) left unit normal of each segment."""
        return self.dirs[:, ::-1] * _LEFT  # (-dy, dx), the signs flipped exactly

    @classmethod
    def of(cls, pts: np.ndarray) -> _Path:
        pts = np.asarray(pts, dtype=np.float64).reshape(-1, 2)
        cum = cumulative_length(pts)
        seg = np.diff(pts, axis=0)
        n = np.hypot(seg[:, 0], seg[:, 1])
        dirs = np.where(n[:, None] > 1e-12, seg / np.where(n > 1e-12, n, 1.0)[:, None], 0.0)
        return cls(pts, cum, dirs)

    def at(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Points (..., 2) and left normals (..., 2) at arc lengths ``s`` (clamped to the ends).

        The points are ``np.interp`` of the vertices over ``cum`` to the last bit (the segment
        found once for both coordinates and the normal, the same slope times the distance into it
        plus its start; its last vertex at or past the end)."""
        last = len(self.cum) - 1
        s = clamp(s, 0.0, self.cum[-1])
        j = np.searchsorted(self.cum, s, side="right") - 1  # (...) the segment s lies in: cum[j] <= s < cum[j + 1]
        i = np.minimum(j, last - 1)
        xy = (np.take(self.slopes, i, axis=0) * (s - np.take(self.cum, i))[..., None]
              + np.take(self.pts, i, axis=0))
        end = j >= last
        if end.any():
            xy[end] = self.pts[last]
        return xy, np.take(self.normals, i, axis=0)

    def at1(self, s: float) -> tuple[float, float, float, float]:
        """``at`` for one arc length: (x, y, normal x, normal y), the same numbers."""
        cum, pts, slopes, normals = self._lists
        s = min(max(s, 0.0), cum[-1])
        last = len(cum) - 1
        j = bisect.bisect_right(cum, s) - 1  # searchsorted(side="right") - 1
        i = min(j, last - 1)
        nx, ny = normals[i]
        if j >= last:
            return pts[last][0], pts[last][1], nx, ny
        d = s - cum[i]
        return slopes[i][0] * d + pts[i][0], slopes[i][1] * d + pts[i][1], nx, ny

    @cached_property
    def _lists(self) -> tuple[list, list, list, list]:
        """cum, pts, slopes and normals as Python floats, for ``at1``."""
        return self.cum.tolist(), self.pts.tolist(), self.slopes.tolist(), self.normals.tolist()


@dataclass(frozen=True)
class _Prepared:
    """One robot's round of candidates before they are rolled out (see ``SpacetimePlanner._prepare``)."""

    driven: np.ndarray  # (F, N) [m] distance driven by each step at each speed fraction
    pull_at: np.ndarray | None  # (O, N) [m] ... by the pull-over profile of each offset (None: no pull-over)
    way: np.ndarray  # (O, J, 3) each offset's way: x, y and the route's arc length there
    length: np.ndarray  # (O, J) [m] its own length from its start
    slopes: np.ndarray  # (O, J-1, 3) way over length, as np.interp takes them (see _interp_rows)
    end: float  # [m] the route's length


class SpacetimePlanner:
    """The space-time decision rule with the interface of ``WorkcellPlanner`` (see the module)."""

    def __init__(self, config: WorkcellConfig, dt_s: float, st: SpacetimeConfig | None = None,
                 routes: RouteManager | None = None, known_routes: dict[str, ObstacleSpec] | None = None,
                 arrival_m: float | None = None) -> None:
        if not dt_s > 0.0:
            raise ValueError(f"dt_s must be > 0, got {dt_s}")
        if arrival_m is not None and not arrival_m > 0.0:
            raise ValueError(f"arrival_m must be > 0 or None, got {arrival_m}")
        self.config, self.dt_s = config, float(dt_s)
        self.st = st or SpacetimeConfig()
        self.routes = routes
        self.known = known_routes or {}
        # a robot this close to its goal has arrived and is off the floor (the world stops it and
        # nothing can hit it there), so what a candidate would meet after that does not count;
        # None where arriving is not the end (production: a robot docks at a station and goes on)
        self.arrival_m = arrival_m
        self._t = self.st.step_s * np.arange(1, round(self.st.horizon_s / self.st.step_s) + 1)  # (N,) [s]
        self._side: dict[str, float] = {}  # robot id -> sign of the offset it was last advised
        # the speed fraction each profile per offset sets off at: the fractions, then the pull-over's (the top)
        self._start_fracs = self.st.speed_fracs + ((max(self.st.speed_fracs),) if self.st.pull_over else ())
        self._profiles = len(self._start_fracs)
        self._nominal = self._nominal_of(self.st, self._profiles)
        self._escapes: dict[tuple[float, float], EscapeSearch] = {}  # (robot radius, wall margin) -> its search
        self.escapes: dict[str, int] = {}  # robot id -> decisions that took the escape search's way
        # robot id -> (t0, (N+1, 2) positions from t0) of the escape way taken in the round before,
        # None where it was advised a candidate: a key for every robot advised in the round before
        self._ways_kept: dict[str, tuple[float, np.ndarray] | None] = {}
        self._paths: dict[str, tuple[np.ndarray, _Path]] = {}  # robot id -> (its route's points, their _Path)
        # per candidate row (offset-major): its offset [m] and the speed fraction it sets off at
        self._row_offsets = np.repeat(np.array(self.st.offsets_m), self._profiles)
        self._row_fracs = np.tile(np.array(self._start_fracs), len(self.st.offsets_m))

    def decide(self, robots: Sequence[RobotView], movers: Sequence[MoverView], t_effect_s: float,
               valid_from_s: float | None = None, learned: dict[str, ObstacleSpec] | None = None,
               standing: Collection[str] = ()) -> list[Decision]:
        """One planning round; one Decision per robot, in input order: plans from ``t_effect_s``,
        valid for ``valid_s`` from ``valid_from_s`` (default: ``t_effect_s``). ``learned``: routes
        learned from the tracks of vehicles whose routes are not known (``workcell_server.patrol``):
        they are predicted along them and, as for a known route, their margins do not widen.
        ``standing``: the ids of such tracks that have stood still for a while (the same module):
        predicted to stand, their margins do not widen either."""
        t_valid = t_effect_s if valid_from_s is None else valid_from_s
        if not robots:
            return []
        learned = learned or {}
        pred = predict_agents(robots, movers, t_effect_s)
        fut_x, fut_y = self._futures(pred, movers, learned)
        # jointly, by priority (robot id order): each robot plans round the plans of the robots
        # before it (their chosen candidates, or their routes at top speed when not advised) and
        # the constant-velocity prediction of the robots after it
        sure = np.array([pred.ids[j] in self.known or pred.ids[j] in learned or pred.ids[j] in standing
                         for j in range(len(pred.ids))], dtype=bool)
        out: dict[int, Decision] = {}
        for k in sorted(range(len(robots)), key=lambda i: robots[i].id):
            decision, cx, cy = self._one(k, robots[k], pred, fut_x, fut_y, sure, t_effect_s, t_valid)
            me = int(pred.robot_rows[k])
            fut_x[me], fut_y[me], sure[me] = cx, cy, True
            out[k] = decision
        return [out[k] for k in range(len(robots))]

    def _futures(self, pred: Prediction, movers: Sequence[MoverView], learned: dict[str, ObstacleSpec] | None = None
                 ) -> tuple[np.ndarray, np.ndarray]:
        """(A, N) predicted positions of every agent: known and ``learned`` routes along them, the
        rest straight."""
        fx = pred.x[:, None] + pred.vx[:, None] * self._t[None, :]
        fy = pred.y[:, None] + pred.vy[:, None] * self._t[None, :]
        learned = learned or {}
        for j, m in enumerate(movers):
            spec = self.known.get(m.id) or learned.get(m.id)
            if spec is not None:
                x, y, _, _ = predict_along_route(spec, (pred.x[j], pred.y[j]), (pred.vx[j], pred.vy[j]), self._t)
                fx[j], fy[j] = x, y
            elif self.routes is not None:
                self._stop_at_walls(fx[j], fy[j], float(pred.x[j]), float(pred.y[j]), float(pred.radius_m[j]))
        return fx, fy

    def _stop_at_walls(self, fx: np.ndarray, fy: np.ndarray, x: float, y: float, radius_m: float) -> None:
        """A mover without a known route goes straight on, but not through a wall or a machine:
        its predicted positions (N,) are cut, in place, where it would touch the first one."""
        assert self.routes is not None
        ray = shapely.LineString([(x, y), (float(fx[-1]), float(fy[-1]))])
        if ray.length <= 0.0:
            return
        hit = self.routes.layout.obstacles.intersection(ray)
        if hit.is_empty:
            return
        reach = max(shapely.Point(x, y).distance(hit) - radius_m, 0.0)
        travel = np.hypot(fx - x, fy - y)
        scale = np.minimum(1.0, reach / np.maximum(travel, 1e-12))
        fx[:] = x + (fx - x) * scale
        fy[:] = y + (fy - y) * scale

    def _route(self, robot: RobotView, x: float, y: float) -> tuple[_Path, float]:
        """The path the candidates follow and the robot's arc length along it: the robot's route,
        or, when its avoidance has taken it more than ``off_route_m`` off it, a route planned
        afresh from where it is (so a robot beside a machine is not held to a line it cannot get
        back to); the straight line to the goal without a layout."""
        pts = self.routes.route_points(robot.id) if self.routes is not None else None
        if pts is None or len(pts) < 2:  # no route, or one of a single point (a robot reported at its goal)
            # the line starts where the robot is, so its arc length there is 0 (what project gives)
            return _Path.of(np.array([[x, y], list(robot.goal)], dtype=np.float64)), 0.0
        held = self._paths.get(robot.id)
        if held is None or held[0] is not pts:  # the arrays of a route are built once, while it is the robot's
            held = self._paths[robot.id] = (pts, _Path.of(pts))
        path = held[1]
        s0 = project(path.pts, path.cum, (x, y))
        near_x, near_y, _, _ = path.at1(s0)
        if self.routes is not None and math.hypot(x - near_x, y - near_y) > self.st.off_route_m:
            try:
                planned = self.routes.route_from((x, y), robot.goal, robot.radius_m)
            except NoRouteError:
                return path, s0
            fresh = _Path.of(planned.waypoints)
            if len(fresh.pts) >= 2:
                # it becomes the robot's route (sent to it with the next routes): left to its route,
                # the robot must follow the one its candidates were checked along, not the old one
                # it was pushed off (which may go back another way, round the other side of a machine)
                self.routes.plan(robot.id, (x, y), robot.goal, robot.radius_m, robot.t_s, reason="replan",
                                 route=planned)
                return fresh, project(fresh.pts, fresh.cum, (x, y))
        return path, s0

    def _one(self, k: int, robot: RobotView, pred: Prediction, fut_x: np.ndarray, fut_y: np.ndarray,
             sure: np.ndarray, t_eff: float, t_valid: float) -> tuple[Decision, np.ndarray, np.ndarray]:
        """Robot ``k``'s decision and the positions (N,) it will follow: the chosen candidate's,
        or the nominal one's when it is left to its route."""
        me = int(pred.robot_rows[k])
        x, y, v = float(pred.x[me]), float(pred.y[me]), float(pred.v[me])
        others = np.array([j for j in range(len(pred.ids)) if j != me], dtype=int)
        c_now = self._indices(pred, me, others)
        mover_age = {pred.ids[j]: float(pred.age_s[j]) for j in others}
        path, s0 = self._route(robot, x, y)
        near = self._within_reach(others, pred, fut_x, fut_y, x, y, robot)
        base = dict(robot_id=robot.id, c_now=c_now, c_next={}, data_age_s=float(pred.age_s[me]), mover_age_s=mover_age)
        field = self._field(pred, near, fut_x, fut_y, sure, robot.radius_m) if near.size else None
        # the nominal candidate alone first (the same numbers as its row among all of them): when
        # it is clear, as on most ticks, the robot is left to its route without the full search;
        # a robot advised in the round before is likely to be again, so it goes to the full search
        # at once, and is left to its route all the same if the nominal row is clear there
        advised_before = robot.id in self._ways_kept
        if not advised_before:
            o, f = divmod(self._nominal, self._profiles)
            nominal = self._prepare(path, s0, robot, x, y, v, (self.st.offsets_m[o],), (self.st.speed_fracs[f],))
            nx, ny, _ = self._candidates(nominal, 0, 0)
            n_contact, _, _, _, _ = self._contacts(nx, ny, pred, near, fut_x, fut_y, sure, robot.radius_m, x, y, 0,
                                                   risk=False, done=self._arrived(nx, ny, robot), field=field)
            if n_contact[0] == NEVER_S:
                return self._left(robot.id, base, v, float(pred.omega[me]), nx[0], ny[0])
        px, py, s_end = self._candidates(self._prepare(path, s0, robot, x, y, v))  # (K, N) positions, (K,) progress
        contact, touch, depth, risk, who = self._contacts(px, py, pred, near, fut_x, fut_y, sure, robot.radius_m,
                                                          x, y, self._nominal, done=self._arrived(px, py, robot),
                                                          field=field, end_others=others)
        if advised_before and contact[self._nominal] == NEVER_S:
            return self._left(robot.id, base, v, float(pred.omega[me]), px[self._nominal], py[self._nominal])
        cost = self._cost(path, robot, s_end, contact, touch, depth, risk, v, self._side.get(robot.id, 0.0),
                          meets_robot=who in pred.ids[pred.n_movers:])  # the robots are the rows after the movers
        best = int(np.argmin(cost))
        bx, by = px[best], py[best]
        o, f = divmod(best, self._profiles)
        pulling = f == len(self.st.speed_fracs)  # the pull-over profile (see _rollout)
        speed = self._start_fracs[f] * robot.max_speed_mps
        offset = self.st.offsets_m[o]
        fallback = bool(contact[best] < NEVER_S)
        way, clear = None, True
        if fallback:  # the escape way of the last round while it is still clear and the robot on it, else a new one
            kept = self._kept_way(robot, pred, near, fut_x, fut_y, sure, x, y, t_eff)
            way = kept.way if kept is not None and kept.first == NEVER_S else None
            if way is None:
                way = self._escape(robot, pred, near, fut_x, fut_y, sure, x, y, v)
                if way is not None and self._sends_back(robot, way, x, y):
                    way = None
            if way is None and kept is not None and kept.hard == NEVER_S and (touch[best] < NEVER_S or
                                                                             kept.first >= contact[best]):
                # no way clear of the margins, but the one it is on still touches nobody and comes
                # inside them no sooner than the best candidate: held (a robot sent another way
                # each round, in the squeeze of a vehicle passing, follows none and is hit)
                way, clear = kept.way, False
            if way is None and self.st.escape_relaxed_frac is not None and touch[best] < NEVER_S:
                # even the best candidate touches someone: a way with less margin, if the robot
                # can drive it touching nobody
                relaxed = self._relaxed(robot, float(pred.theta[me]), pred, near, fut_x, fut_y, sure, x, y, v, t_eff,
                                        field)
                if relaxed is not None:
                    way, clear = relaxed, False
            if way is None and touch[best] < NEVER_S:
                # even the best candidate touches someone: an arc from the robot's heading that
                # touches nobody, if there is one (it stops where the route's ways cannot reach)
                arc = self._arc(robot, float(pred.theta[me]), pred, near, fut_x, fut_y, sure, x, y, v, field)
                if arc is not None:
                    way, clear = arc, False
        self._ways_kept[robot.id] = None if way is None else (t_eff, np.vstack(([[x, y]], way)))
        if way is not None:  # off the route, and clear of everyone (or the least bad way, held)
            bx, by, fallback = way[:, 0], way[:, 1], not clear
            speed = min(float(math.hypot(bx[0] - x, by[0] - y) / self.st.step_s), robot.max_speed_mps)
            self.escapes[robot.id] = self.escapes.get(robot.id, 0) + 1
        elif offset != 0.0:
            self._side[robot.id] = math.copysign(1.0, offset)
        sub = (float(bx[-1]), float(by[-1])) if pulling and way is None else self._subgoal(bx, by, path, x, y)
        plan = self._plan(bx, by, x, y, t_eff) if self.st.send_plan else None
        return Decision(triggered=True, target_id=who, v_mps=speed, omega_radps=0.0,
                        cost=float(cost[best]), subgoal=sub, advised_speed_mps=speed,
                        valid_until_s=t_valid + self.st.valid_s, fallback=fallback, plan=plan,
                        **base), bx, by

    def _sends_back(self, robot: RobotView, way: np.ndarray, x: float, y: float) -> bool:
        """Whether the escape way (N, 2) from (x, y) sends a robot at over NO_WAY_BACK_FRAC of its top
        speed back the way it came (it would stop to turn round, and the next round drop the way)."""
        return robot.v > NO_WAY_BACK_FRAC * robot.max_speed_mps and _goes_back(
            robot, np.concatenate(([0.0], self._t)), np.vstack(([[x, y]], way)))

    def _relaxed(self, robot: RobotView, theta: float, pred: Prediction, near: np.ndarray, fut_x: np.ndarray, fut_y: np.ndarray,
                 sure: np.ndarray, x: float, y: float, v: float, t_eff: float,
                 field: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None) -> np.ndarray | None:
        """Where no way keeps the margins and even the best candidate touches someone: the escape
        search's way with less margin (``relaxed``), if the robot following it
        (``cell.plan_follow.track_plan``, from its heading and speed) touches nobody; else None.
        (fms 134 at 200 ms: a cart overtaking in a 1.7 m aisle, a person crossing ahead and
        stopping at the wall; fms 70: a cart coming down behind and a vehicle up ahead, the robot
        between their lanes. With the full margins nothing was free, and the best candidate ran
        ahead of the cart and was hit.)"""
        way = self._escape(robot, pred, near, fut_x, fut_y, sure, x, y, v, relaxed=True)
        if way is None or self._sends_back(robot, way, x, y):
            return None
        plan = self._plan(way[:, 0], way[:, 1], x, y, t_eff)
        every = max(int(round(self.st.step_s / self.dt_s)), 1)
        driven = track_plan(plan.t0_s, plan.dt_s, plan.xy, plan.v, x, y, theta, v, robot.max_speed_mps,
                            robot.max_turn_rate_radps, robot.max_accel_mps2 or math.inf, self.dt_s,
                            every * len(self._t), every)
        _, hard, _, _, _ = self._contacts(driven[None, :, 0], driven[None, :, 1], pred, near, fut_x, fut_y, sure,
                                          robot.radius_m, x, y, 0, risk=False, field=field,
                                          slack_m=self.st.touch_slack_m)
        return way if hard[0] == NEVER_S else None

    def _arc(self, robot: RobotView, theta: float, pred: Prediction, near: np.ndarray, fut_x: np.ndarray,
             fut_y: np.ndarray, sure: np.ndarray, x: float, y: float, v: float,
             field: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None) -> np.ndarray | None:
        """Of the arcs from (x, y) heading ``theta`` at speed ``v`` (``_arcs``), the positions (N, 2)
        of the one that touches nobody and comes least deep inside the margins (then: ends
        nearest the goal); None if every one touches someone."""
        ax, ay = self._arcs(robot, theta, x, y, v)
        _, hard, depth, _, _ = self._contacts(ax, ay, pred, near, fut_x, fut_y, sure, robot.radius_m, x, y, 0,
                                              risk=False, done=self._arrived(ax, ay, robot), field=field,
                                              slack_m=self.st.touch_slack_m)
        ok = np.flatnonzero(hard == NEVER_S)
        if not ok.size:
            return None
        to_goal = np.hypot(ax[ok, -1] - robot.goal[0], ay[ok, -1] - robot.goal[1])
        j = int(ok[np.lexsort((to_goal, depth[ok]))[0]])
        return np.stack([ax[j], ay[j]], -1)

    def _arcs(self, robot: RobotView, theta: float, x: float, y: float, v: float) -> tuple[np.ndarray, np.ndarray]:
        """(K, N) positions at the roll-out times of a unicycle from (x, y) heading ``theta`` [rad]
        at speed ``v``: for each of ARC_SPEED_FRACS x ARC_TURN_FRACS x ARC_HOLD_S, that speed and
        turn rate held (the speed reached with the acceleration limit) for that long, then a stop."""
        h = self.st.step_s / ARC_SUBSTEPS
        t = h * np.arange(1, len(self._t) * ARC_SUBSTEPS + 1)[None, :]  # (1, n) [s] ends of the substeps
        frac, turn, hold = (g.reshape(-1, 1) for g in np.meshgrid(
            np.array(ARC_SPEED_FRACS), np.array(ARC_TURN_FRACS), np.array(ARC_HOLD_S), indexing="ij"))
        accel = robot.max_accel_mps2 if robot.max_accel_mps2 else 1e9  # [m/s^2] (none given: at once)
        target = frac * robot.max_speed_mps
        on = np.minimum(t, hold)  # [s] on the arc so far
        toward = target + np.sign(v - target) * np.maximum(np.abs(v - target) - accel * on, 0.0)  # held from `hold` on
        speed = np.where(t <= hold, toward, np.maximum(toward - accel * (t - hold), 0.0))
        heading = theta + turn * robot.max_turn_rate_radps * on
        px = x + np.cumsum(speed * np.cos(heading), axis=1) * h
        py = y + np.cumsum(speed * np.sin(heading), axis=1) * h
        return px[:, ARC_SUBSTEPS - 1::ARC_SUBSTEPS], py[:, ARC_SUBSTEPS - 1::ARC_SUBSTEPS]

    def _left(self, robot_id: str, base: dict, v: float, omega: float, nx: np.ndarray, ny: np.ndarray
              ) -> tuple[Decision, np.ndarray, np.ndarray]:
        """A robot whose nominal candidate is clear is left to its route: no advice, its current
        control, the nominal positions (N,) as its future; what it was advised is forgotten."""
        self._side.pop(robot_id, None)
        self._ways_kept.pop(robot_id, None)  # released: a later escape is searched afresh
        return Decision(triggered=False, target_id=None, v_mps=v, omega_radps=omega, cost=0.0, subgoal=None,
                        advised_speed_mps=None, valid_until_s=None, **base), nx, ny

    def _kept_way(self, robot: RobotView, pred: Prediction, near: np.ndarray, fut_x: np.ndarray, fut_y: np.ndarray,
                  sure: np.ndarray, x: float, y: float, t_eff: float) -> _Kept | None:
        """The last round's escape way (N, 2) from ``t_eff`` on (its end held), if the robot is on it
        (within KEEP_ON_WAY_M of where it should be now, and not driving away from where the way
        goes next), with when it first comes inside the margins and when it first touches
        (inf: never); else None.
        (The search from a slightly different start can fail where the way it found still holds, and
        a robot sent another way each round follows none.)"""
        kept = self._ways_kept.get(robot.id)
        if kept is None:
            return None
        t0, pts = kept
        t = np.concatenate(([t0], t0 + self._t))
        wx, wy = np.interp(t_eff + self._t, t, pts[:, 0]), np.interp(t_eff + self._t, t, pts[:, 1])
        now = (float(np.interp(t_eff, t, pts[:, 0])), float(np.interp(t_eff, t, pts[:, 1])))
        if math.hypot(now[0] - x, now[1] - y) > KEEP_ON_WAY_M:
            return None
        if robot.v > KEEP_MOVING_MPS and _goes_back(robot, t - t_eff, pts):
            return None  # it asks a robot under way to go back: a unicycle cannot, so look again
        first, hard, _, _, _ = self._contacts(wx[None], wy[None], pred, near, fut_x, fut_y, sure, robot.radius_m, x, y,
                                              0, risk=False, slack_m=self.st.touch_slack_m)
        return _Kept(np.stack([wx, wy], -1), float(first[0]), float(hard[0]))

    def _escape(self, robot: RobotView, pred: Prediction, near: np.ndarray, fut_x: np.ndarray, fut_y: np.ndarray,
                sure: np.ndarray, x: float, y: float, v: float, relaxed: bool = False) -> np.ndarray | None:
        """The escape search's way (N, 2) for a robot none of whose candidates keeps the margin
        (``workcell_server.escape``), with the same margins (``relaxed``: ``escape_relaxed_frac`` of
        the margin alone, and the wall margin); None without one or without a layout."""
        if not self.st.escape or self.routes is None:
            return None
        st = self.st
        wall_m = min(st.wall_margin_m, st.escape_wall_margin_m) if relaxed else st.escape_wall_margin_m
        search = self._escapes.get((robot.radius_m, wall_m))
        if search is None:
            obstacles = self.routes.layout.obstacles
            if obstacles.is_empty:
                return None
            x0, y0, x1, y1 = obstacles.bounds
            search = self._escapes[(robot.radius_m, wall_m)] = EscapeSearch(
                obstacles, (x0 - 0.5, y0 - 0.5, x1 + 0.5, y1 + 0.5), robot.radius_m, wall_m)
        t = np.concatenate(([0.0], self._t))
        fx = np.concatenate((pred.x[near][:, None], fut_x[near]), axis=1)
        fy = np.concatenate((pred.y[near][:, None], fut_y[near]), axis=1)
        if relaxed:
            assert st.escape_relaxed_frac is not None
            margins = st.escape_relaxed_frac * self._margins(pred, near, np.ones_like(sure), t)
        else:
            margins = self._margins(pred, near, sure, t)
        reach = robot.radius_m + pred.radius_m[near][:, None] + margins
        return search.plan(x, y, v, robot.goal, robot.max_speed_mps, robot.max_accel_mps2 or math.inf, t, fx, fy,
                           reach, self._t)

    def _plan(self, cx: np.ndarray, cy: np.ndarray, x: float, y: float, t_eff: float) -> PlanAdvice:
        """The candidate as a plan from the robot's predicted position at ``t_eff``."""
        xs, ys = np.concatenate(([x], cx)), np.concatenate(([y], cy))
        v = np.hypot(np.diff(xs), np.diff(ys)) / self.st.step_s
        v = np.concatenate((v, v[-1:]))
        return PlanAdvice(t0_s=t_eff, dt_s=self.st.step_s, xy=tuple(zip(xs.tolist(), ys.tolist(), strict=True)),
                          v=tuple(v.tolist()))

    def _within_reach(self, others: np.ndarray, pred: Prediction, fut_x: np.ndarray, fut_y: np.ndarray,
                      x: float, y: float, robot: RobotView) -> np.ndarray:
        """The agents of ``others`` that some candidate could touch: within the robot's reach
        (top speed x time, both radii, the largest margin) at some step of the horizon."""
        if not others.size:
            return others
        st = self.st
        reach = (robot.max_speed_mps * self._t[None, :] + robot.radius_m + pred.radius_m[others][:, None]
                 + st.margin_m + st.spread_max_m + st.step_s * robot.max_speed_mps)
        close = np.hypot(fut_x[others] - x, fut_y[others] - y) <= reach
        return others[close.any(axis=1)]

    @staticmethod
    def _nominal_of(st: SpacetimeConfig, profiles: int) -> int:
        """Candidate row of the nominal plan: on the route (offset 0) at the top speed fraction."""
        o = st.offsets_m.index(0.0) if 0.0 in st.offsets_m else 0
        f = st.speed_fracs.index(max(st.speed_fracs))
        return o * profiles + f

    def _rollout(self, path: _Path, s0: float, robot: RobotView, x: float, y: float, v: float,
                 offsets: Sequence[float] | None = None, fracs: Sequence[float] | None = None
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Candidate positions (K, N), K = offsets x speed profiles (offset-major; by default the
        configured ones: each speed fraction, then, with ``pull_over``, the top one up to where
        the offset is reached and a stop there), and each one's arc length along the route at the
        horizon (K,), from arc length ``s0``. Each candidate drives its offset's way (``_ways``)
        at its speed profile: its position at a time is where the way's length equals the
        distance driven by then."""
        return self._candidates(self._prepare(path, s0, robot, x, y, v, offsets, fracs))

    def _prepare(self, path: _Path, s0: float, robot: RobotView, x: float, y: float, v: float,
                 offsets: Sequence[float] | None = None, fracs: Sequence[float] | None = None) -> _Prepared:
        """What the candidates of ``_rollout`` share: each offset's way and each speed profile's
        distance driven (``_candidates`` then rolls out all of them, or one)."""
        st, t = self.st, self._t
        pull = st.pull_over and fracs is None
        offsets = st.offsets_m if offsets is None else offsets
        fracs = st.speed_fracs if fracs is None else fracs
        p0x, p0y, n0x, n0y = path.at1(s0)
        e0 = float(np.dot(np.array([x - p0x, y - p0y]), np.array([n0x, n0y])))  # signed lateral offset now
        vt = np.array(fracs) * robot.max_speed_mps  # (F,) target speeds
        a = robot.max_accel_mps2 or math.inf
        speeds = vt[:, None] + (v - vt[:, None]) * clamp(1.0 - a * t[None, :] / np.maximum(
            np.abs(v - vt[:, None]), 1e-9), 0.0, 1.0)  # (F, N) accel-limited
        driven = np.cumsum(speeds * st.step_s, axis=1)  # (F, N) [m] distance driven by each step
        # the grid of every way is the same whatever the offsets asked for, so the nominal
        # candidate alone has the numbers of its row among all of them
        reach = max(robot.max_speed_mps, v) * st.horizon_s + WAY_SLACK * max(max(map(abs, st.offsets_m)), abs(e0))
        way, length = self._ways(path, s0, e0, np.array(offsets, dtype=np.float64), reach,
                                 (x - (p0x + e0 * n0x), y - (p0y + e0 * n0y)))
        pull_at = None
        if pull:  # the lateral way to go takes this much driving at the steepest, or the braking does
            slope = st.lateral_slope
            reach_at = np.abs(np.array(offsets) - e0) * math.hypot(1.0, slope) / slope
            brake = v * v / (2.0 * a) if math.isfinite(a) else 0.0
            pull_at = np.minimum(driven[int(np.argmax(fracs))], np.maximum(reach_at, brake)[:, None])  # (O, N)
        return _Prepared(driven, pull_at, way, length, _slopes_rows(length, way), float(path.cum[-1]))

    def _candidates(self, prep: _Prepared, o: int | None = None, f: int | None = None
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``_rollout``'s numbers for every candidate of ``prep``, or only for the one of offset
        row ``o`` and speed fraction ``f`` (not the pull-over profile): the same as its row among
        them all."""
        n = len(self._t)
        if o is None:
            way, length, slopes = prep.way, prep.length, prep.slopes
            profiles = len(prep.driven) + int(prep.pull_at is not None)
            dist = np.empty((len(length), profiles, n))  # (O, profiles, N) [m] driven along each way
            dist[:, :len(prep.driven)] = prep.driven
            if prep.pull_at is not None:
                dist[:, -1] = prep.pull_at
        else:
            way, length, slopes = prep.way[o:o + 1], prep.length[o:o + 1], prep.slopes[o:o + 1]
            dist = prep.driven[f].reshape(1, 1, n)
        dist = np.minimum(dist, length[:, -1:, None])  # a way that ends (the route's end) holds there
        at = _interp_rows(dist, length, way, slopes)  # (O, profiles, N, 3): x, y, arc length along the route
        return at[..., 0].reshape(-1, n), at[..., 1].reshape(-1, n), np.minimum(at[:, :, -1, 2], prep.end).reshape(-1)

    def _ways(self, path: _Path, s0: float, e0: float, offsets: np.ndarray, reach_m: float,
              start_error: tuple[float, float] = (0.0, 0.0)) -> tuple[np.ndarray, np.ndarray]:
        """The way a candidate of each offset drives, sampled at WAY_SAMPLES points: (O, J, 3) its
        x, y and the route's arc length there, and (O, J) the way's own length from its start.

        The lateral offset moves from ``e0`` towards its target at up to atan(lateral_slope) from
        the route, the rest of the driving being forward progress (closed form: after driving ell
        the lateral distance covered is min(|offset - e0|, ell sin), and the driving spent on it
        lost (1 - cos) / sin of forward progress per metre). At a corner of the route a way keeps
        its offset as a real path does: on the inside it turns where the two offset lines meet
        (it does not run on past them and come back), on the outside it cuts straight across
        from one offset line to the next (so no candidate jumps round a corner in one step: the
        way's length is what the robot must drive). Where the robot is not at its offset's point
        (beside a corner, past the route's end) the ways start at the robot all the same:
        ``start_error`` [m], the robot less that point, fades out over the first START_BLEND_M."""
        st = self.st
        slope = st.lateral_slope
        sin_max, cos_max = slope / math.hypot(1.0, slope), 1.0 / math.hypot(1.0, slope)
        ell = _ARANGE_WAY * (reach_m / (WAY_SAMPLES - 1))  # np.linspace(0, reach_m, WAY_SAMPLES)'s numbers
        ell[-1] = reach_m
        ell = ell[None, :]  # (1, J) [m] driven, as if the route were straight
        gap = offsets[:, None] - e0  # (O, 1) [m] lateral way to go
        lateral = np.minimum(np.abs(gap), sin_max * ell)  # (O, J)
        e = e0 + np.sign(gap) * lateral
        u = s0 + ell - lateral * (1.0 - cos_max) / sin_max
        pts, nrm = path.at(u)  # (O, J, 2)
        xy = pts + e[..., None] * nrm
        u = np.minimum(u, path.cum[-1])
        lo, hi = float(u.min()), float(u.max())
        for uj, half, cross, vertex, mitre in path.corners:  # the inside of each corner the ways pass
            trim = half * float(np.abs(e).max())
            if uj + trim < lo or uj - trim > hi:
                continue
            inside = (e * cross > 0.0) & (np.abs(u - uj) < np.abs(e) * half)
            if inside.any():
                xy[inside] = vertex + e[inside][:, None] * mitre
        fade = np.maximum(1.0 - ell[0] / START_BLEND_M, 0.0)[None, :, None]  # (1, J, 1)
        xy = xy + fade * np.array(start_error)
        way = np.empty(xy.shape[:2] + (3,))
        way[..., :2], way[..., 2] = xy, u
        d = np.diff(xy, axis=1)
        length = np.zeros(u.shape)  # (O, J) [m] the way's length from its start
        np.cumsum(np.hypot(d[..., 0], d[..., 1]), axis=1, out=length[:, 1:])
        return way, length

    def _contacts(self, px: np.ndarray, py: np.ndarray, pred: Prediction, others: np.ndarray,
                  fut_x: np.ndarray, fut_y: np.ndarray, sure: np.ndarray, radius_m: float,
                  x0: float, y0: float, nominal: int, risk: bool = True, done: np.ndarray | None = None,
                  field: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None = None,
                  end_others: np.ndarray | None = None, slack_m: float = 0.0
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, str | None]:
        """Per candidate: the first time [s] it comes inside the margins (inf: never), the first
        time it touches (a real contact: closer than both radii and ``slack_m`` to an agent, or a
        wall at the robot's radius), the time-weighted penetration
        [m s] and the end-state risk in [0, 1] (see ``_terminal``; zeros unless ``risk``); and who
        the candidate of row ``nominal`` meets first before it arrives. ``sure`` (A,): the agents
        whose futures are known (a route or a plan), the others' margins grow with time. ``done``
        (K, N): the steps after the candidate has arrived (``_arrived``), at which nothing counts
        and nobody met is named. ``field``: ``_field`` of ``others``, when it is at hand.
        ``end_others``: the agents the end-state risk counts (default ``others``); the full
        search gives every other agent, also those no candidate can reach within the horizon,
        which may still meet a candidate soon after it (table1: obs2, coming in from the right,
        3 s after the horizon of a robot passing obs1 on the right)."""
        st, t = self.st, self._t
        both = np.zeros((2,) + px.shape)  # (2, K, N) [m] deepest penetration of the margins at each
        pen, hard = both  # step, and of the true radii (a real touch); views, filled in place
        who: str | None = None
        live = np.ones(px.shape[1], dtype=bool) if done is None else ~done[nominal]  # (N,) before it arrives
        if others.size:
            fx, fy, margin, reach = self._field(pred, others, fut_x, fut_y, sure, radius_m) if field is None else field
            gap = np.hypot(px[None] - fx, py[None] - fy) - reach  # (A', K, N) [m]
            np.maximum(pen, np.maximum(-gap, 0.0).max(axis=0), out=pen)
            np.maximum(hard, np.maximum(slack_m - (gap + margin), 0.0).max(axis=0), out=hard)
            nom = (gap[:, nominal] < 0.0) & live[None, :]  # (A', N): nobody met after arriving is named
            if nom.any():
                n_first = int(np.argmax(nom.any(axis=0)))
                who = pred.ids[int(others[int(np.argmax(nom[:, n_first]))])]
        if self.routes is not None and (self.routes.layout.walls or self.routes.layout.machines):
            # the wall margin is kept where there is room for it; a robot already closer than that
            # (pushed by its avoidance) only must not get closer still, or it could never move
            layout, cap = self.routes.layout, radius_m + st.wall_margin_m + WALL_SLACK_M  # nothing farther counts
            here = float(layout.clearance(np.array(x0), np.array(y0), cap))
            keep = max(min(radius_m + st.wall_margin_m, here - WALL_SLACK_M), radius_m)
            clear = layout.clearance(px, py, cap)
            wall_pen = np.maximum(keep - clear, 0.0)
            np.maximum(pen, wall_pen, out=pen)
            np.maximum(hard, np.maximum(radius_m - clear, 0.0), out=hard)
            if who is None and ((wall_pen[nominal] > 0.0) & live).any():
                who = "wall"
        if done is not None:
            pen[done], hard[done] = 0.0, 0.0
        # a contact is the end of the run: the candidate stays in it for the rest of the horizon
        # (and a wall is a line, so a candidate through it must not look free beyond it)
        both = np.maximum.accumulate(both, axis=2)
        pen = both[0]
        first, first_hard = _first(both, t)
        weight = 1.0 - t / st.horizon_s + 0.05  # sooner counts more
        depth = (pen * weight[None, :]).sum(axis=1) * st.step_s
        end_risk = np.zeros(px.shape[0])
        end_others = others if end_others is None else end_others
        if risk and end_others.size and st.terminal_s > 0.0:
            end_risk = self._terminal(px, py, pred, end_others, fut_x, fut_y, radius_m)
            if done is not None:
                end_risk[done[:, -1]] = 0.0
        return first, first_hard, depth, end_risk, who

    def _arrived(self, px: np.ndarray, py: np.ndarray, robot: RobotView) -> np.ndarray | None:
        """(K, N) whether each candidate has reached the goal by each step (None: arriving is not
        the end, see ``arrival_m``)."""
        if self.arrival_m is None:
            return None
        at = np.hypot(px - robot.goal[0], py - robot.goal[1]) <= self.arrival_m
        return np.logical_or.accumulate(at, axis=1)

    def _field(self, pred: Prediction, others: np.ndarray, fut_x: np.ndarray, fut_y: np.ndarray, sure: np.ndarray,
               radius_m: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """What ``_contacts`` checks candidates against, each (A', 1, N): the futures of ``others``
        (x, y), their margins and the reach (both radii and the margin)."""
        margin = self._margins(pred, others, sure, self._t)[:, None, :]
        return (fut_x[others][:, None, :], fut_y[others][:, None, :], margin,
                radius_m + pred.radius_m[others][:, None, None] + margin)

    def _margins(self, pred: Prediction, agents: np.ndarray, sure: np.ndarray, t: np.ndarray) -> np.ndarray:
        """(len(agents), len(t)) [m] the clearance kept from each agent at times ``t``: the margin,
        widened for an agent whose future is not known (it may turn or stop) by up to
        ``spread_max_m``. The candidates and the escape search keep the same one."""
        st = self.st
        speed = np.hypot(pred.vx[agents], pred.vy[agents])
        spread = np.where(sure[agents], 0.0, st.spread_mps + st.spread_of_speed * speed)
        return st.margin_m + np.minimum(spread[:, None] * t[None, :], st.spread_max_m)

    def _terminal(self, px: np.ndarray, py: np.ndarray, pred: Prediction, others: np.ndarray,
                  fut_x: np.ndarray, fut_y: np.ndarray, radius_m: float) -> np.ndarray:
        """Risk of each candidate's end state in [0, 1]: how soon it would touch one of ``others``
        if everyone held their velocity from the horizon on (a candidate that waits in a vehicle's
        way pays here)."""
        st = self.st
        ox, oy = fut_x[others, -2:], fut_y[others, -2:]  # (A', 2) the others' last two steps
        rvx, rvy = (px[:, -1] - px[:, -2]) / st.step_s, (py[:, -1] - py[:, -2]) / st.step_s  # (K,)
        ovx, ovy = (ox[:, 1] - ox[:, 0]) / st.step_s, (oy[:, 1] - oy[:, 0]) / st.step_s  # (A',)
        ttc = time_to_contact_xy(ox[None, :, 1] - px[:, -1, None], oy[None, :, 1] - py[:, -1, None],
                                 rvx[:, None] - ovx[None, :], rvy[:, None] - ovy[None, :],
                                 radius_m + pred.radius_m[others] + st.margin_m)  # (K, A')
        return clamp(1.0 - ttc.min(axis=1) / st.terminal_s, 0.0, 1.0)

    def _cost(self, path: _Path, robot: RobotView, s_end: np.ndarray, near: np.ndarray, contact: np.ndarray,
              depth: np.ndarray, risk: np.ndarray, v: float, side: float, meets_robot: bool = False) -> np.ndarray:
        """Route left at the horizon [m], offset (to the left: more so where it ``meets_robot``),
        speed change and side switch, and the contact
        terms: a real contact costs ``w_contact`` the sooner it comes (whatever its depth: a touch
        is a collision) and coming inside the margin ``w_near`` the sooner it comes (so where no
        candidate keeps the margin, one that still misses wins), plus the time-weighted depth and
        the end state's risk."""
        st = self.st
        lost = path.cum[-1] - s_end  # [m] route left at the horizon
        offsets, frac = self._row_offsets, self._row_fracs
        change = np.abs(frac - v / max(robot.max_speed_mps, 1e-9))
        switch = (side != 0.0) & (offsets * side < 0.0)
        w_left = st.w_left_robot if meets_robot else st.w_left
        return (lost + st.w_offset * np.abs(offsets) + w_left * np.maximum(offsets, 0.0) + st.w_speed * change
                + st.w_switch * switch + st.w_contact * self._soon(contact) + st.w_near * self._soon(near)
                + st.w_depth * depth + st.w_terminal * risk)

    def _soon(self, t_s: np.ndarray) -> np.ndarray:
        """0 for no contact (inf), else from 1.05 (at once) down to 0.05 (at the horizon)."""
        return np.where(np.isfinite(t_s), 1.0 - np.minimum(t_s, self.st.horizon_s) / self.st.horizon_s + 0.05, 0.0)

    def _subgoal(self, cx: np.ndarray, cy: np.ndarray, path: _Path, x: float, y: float) -> tuple[float, float]:
        """A point on the candidate ``lookahead_m`` away (the route ahead when it stands still)."""
        d = np.hypot(cx - x, cy - y)
        far = np.flatnonzero(d >= self.st.lookahead_m)
        if far.size:
            return float(cx[far[0]]), float(cy[far[0]])
        s = project(path.pts, path.cum, (x, y))
        ahead, _ = path.at(np.array(s + self.st.lookahead_m))
        return float(ahead[0]), float(ahead[1])

    @staticmethod
    def _indices(pred: Prediction, me: int, others: np.ndarray) -> dict[str, float]:
        """The paper's C_j for the record (min collision index per vehicle in summary.json)."""
        if not others.size:
            return {}
        c = collision_index_xy(pred.x[others] - pred.x[me], pred.y[others] - pred.y[me],
                               pred.vx[me] - pred.vx[others], pred.vy[me] - pred.vy[others])
        return {pred.ids[j]: float(cj) for j, cj in zip(others.tolist(), c.tolist(), strict=True)}


def _first(pen: np.ndarray, t: np.ndarray) -> np.ndarray:
    """(..., K) the first time [s] of ``t`` (N,) at which ``pen`` (..., K, N) is positive (inf: never)."""
    hit = pen > 0.0
    return np.where(hit.any(axis=-1), t[np.argmax(hit, axis=-1)], NEVER_S)


def _slopes_rows(xp: np.ndarray, fp: np.ndarray) -> np.ndarray:
    """(R, J-1, C) the slopes ``np.interp`` takes between the knots ``xp`` (R, J) of the values
    ``fp`` (R, J, C); nan on a segment of no length (never the one a point lies in)."""
    run = np.diff(xp, axis=1)
    return np.diff(fp, axis=1) / np.where(run > 0.0, run, np.nan)[:, :, None]


def _interp_rows(x: np.ndarray, xp: np.ndarray, fp: np.ndarray, slopes: np.ndarray) -> np.ndarray:
    """``np.interp(x[r], xp[r], fp[r, :, c])`` for every row r and column c, to the last bit.

    x: (R, ...) the points; xp: (R, J) each row's nondecreasing knots; fp: (R, J, C) the values,
    C columns of them (the way a candidate drives is sampled at the same knots for its x, y and
    arc length, so the segment each point lies in is found once for all three); slopes:
    ``_slopes_rows(xp, fp)``. Returns (R, ..., C)."""
    rows, knots = xp.shape
    j = np.empty(x.shape, dtype=np.intp)  # (R, ...) xp[r, j] <= x < xp[r, j + 1], as np.interp finds it
    for r in range(rows):
        j[r] = np.searchsorted(xp[r], x[r], side="right")
    j -= 1
    base = np.arange(rows).reshape((rows,) + (1,) * (x.ndim - 1))
    i = clamp(j, 0, knots - 2)
    at, at_slope = base * knots + i, base * (knots - 1) + i  # flat indices of the segment's start and slope
    cols = fp.shape[2]
    y = (np.take(slopes.reshape(-1, cols), at_slope, axis=0) * (x - np.take(xp, at))[..., None]
         + np.take(fp.reshape(-1, cols), at, axis=0))
    below, end = j < 0, j >= knots - 1
    if below.any():
        y[below] = np.broadcast_to(fp[:, 0].reshape(base.shape + (cols,)), y.shape)[below]
    if end.any():
        y[end] = np.broadcast_to(fp[:, -1].reshape(base.shape + (cols,)), y.shape)[end]
    return y
