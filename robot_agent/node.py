"""The onboard computer as a bus node: state + sonar in, velocity command out; reports and
subgoals over the impaired wireless link to and from the workcell. Every command of the planner
passes the onboard collision monitor (``robot_agent.collision_monitor``, on unless the config's
``collision_monitor`` is None), which may lower or zero its speed but never its turn rate.

Lockstep: the agent acts on tick k once it holds the world's Tick k (sent after the state and scan
of tick k) and, when a workcell takes part, the workcell's TickDone k-1, so every subgoal sent for
tick k-1 has reached the link by then. Real time: it acts on every tick as it comes, and commands
zero speed if no state arrives for ``STATE_TIMEOUT_S``.

    node = AgentNode(AgentConfig(cell="cell1", robot=spec, ...), planner=DirectPlanner())
    outputs = node.on_message(key, msg, now)   # -> [(key, VelocityCommand), (key, RobotReport)]
"""

from __future__ import annotations

import logging
import math
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np

from cell.geometry import sensor_angles, wrap_angle
from cell.plan_follow import follow_plan, turn_first
from cell.scenario import SonarSpec
from protocol import keys
from protocol.clock import FUTURE_SLACK_S, TickGuard
from protocol.link import ImpairedLink, LinkImpairment
from protocol.messages import (
    Heartbeat,
    Message,
    RobotReport,
    RobotState,
    Route,
    SonarScan,
    Subgoal,
    Task,
    Tick,
    TickDone,
    VelocityCommand,
)
from robot_agent.collision_monitor import CollisionMonitor, MonitorConfig
from robot_agent.route_follow import RouteFollower
from robot_agent.speed import turn_reach_speed

log = logging.getLogger(__name__)
STATE_TIMEOUT_S = 0.5  # [s] real time without state -> zero speed
BOUNDS_MARGIN_M = 5.0  # [m] a subgoal farther than this outside the scenario is refused
ROUTE_LOOKAHEAD_M = 1.2  # [m] look-ahead along a held route
LINK_SILENT_S = 3.0  # [s] without a workcell heartbeat: the link is silent
MAX_SUBGOAL_VALID_S = 3.0  # [s] cap on a subgoal's validity, whatever it says (never stretched by delay)
TIME_TOL_S = 1e-9  # [s] sim times this close are equal
SAME_POINT_M = 1e-9  # [m] points this close are the same
ROUTE_TURN_FIRST_RAD = math.radians(60.0)  # [rad] heading error to a route's look-ahead beyond which it turns in place
DOCK_FRACTION = 0.6  # production: it docks this far inside the goal tolerance (and undocks outside it)
APPROACH_DECEL_FRAC = 0.8  # production: it slows to stop at a station with this share of its deceleration
APPROACH_DECEL_MPS2 = 0.5  # [m/s^2] its deceleration when the robot has no acceleration limit
FINAL_APPROACH_M = 0.6  # [m] production: this near a station it faces it and rolls in
FINAL_TURN_GAIN = 2.5  # [1/s] turn rate per radian of heading error on that final approach


class PlannerLike(Protocol):
    name: str

    def step(self, ranges: np.ndarray, pose: tuple[float, float, float], target: tuple[float, float],
             max_speed_mps: float, max_turn_rate_radps: float, speed_cap_mps: float | None = None,
             goal_distance_m: float | None = None) -> Any: ...


@dataclass(frozen=True)
class RobotLimits:
    """What the agent knows of its own robot (from the scenario)."""

    id: str
    goal: tuple[float, float]
    max_speed_mps: float
    max_turn_rate_radps: float
    max_accel_mps2: float | None
    radius_m: float

    @classmethod
    def from_spec(cls, spec: Any) -> RobotLimits:
        """From a scenario's ``RobotSpec``."""
        return cls(id=spec.id, goal=tuple(spec.goal), max_speed_mps=spec.max_speed_mps,
                   max_turn_rate_radps=spec.max_turn_rate_radps, max_accel_mps2=spec.max_accel_mps2,
                   radius_m=spec.radius_m)


@dataclass(frozen=True)
class AgentConfig:
    cell: str
    robot: RobotLimits
    mode: str = "lockstep"  # 'lockstep' | 'realtime'
    downlink: LinkImpairment = field(default_factory=LinkImpairment)
    workcell_id: str = keys.WORKCELL.name  # the only sender whose subgoals and routes are accepted
    route_lookahead_m: float = ROUTE_LOOKAHEAD_M  # [m] steer at this point ahead on a held route
    sonar_count: int | None = None  # sensors of its ring: a scan of another length is refused
    max_subgoal_valid_s: float = MAX_SUBGOAL_VALID_S  # [s] a subgoal is held at most this long after it was sent
    bounds: tuple[float, float, float, float] = (-math.inf, -math.inf, math.inf, math.inf)  # xmin, ymin, xmax, ymax
    sonar_max_range_m: float = SonarSpec().max_range_m  # [m] a reading this far means nothing sensed
    sonar_min_range_m: float = SonarSpec().min_range_m  # [m] a reading this near means this near or nearer
    collision_monitor: MonitorConfig | None = field(default_factory=MonitorConfig)  # None: off
    production: bool = False  # the scenario has transport jobs: it drives the workcell's tasks
    goal_tolerance_m: float = 0.15  # [m] the world's: a station is reached (and docked at) within it
    dt_s: float | None = None  # [s] the scenario's step: a tick of another is refused (None: the first tick's)


@dataclass
class AgentCounters:
    ticks: int = 0
    subgoals_received: int = 0
    subgoals_applied: int = 0  # distinct subgoals that steered the robot
    subgoals_applied_ticks: int = 0
    subgoals_stale: int = 0
    subgoals_invalid: int = 0
    subgoals_unknown_sender: int = 0
    routes_received: int = 0
    routes_applied: int = 0  # route versions taken up
    route_ticks: int = 0  # ticks steered along a route (no subgoal held)
    watchdog_stops: int = 0
    scans_refused: int = 0  # scans whose length is not the ring's
    refused: int = 0  # impossible messages: advice from the future, a tick jump or step back (protocol.clock)
    link_silences: int = 0  # times the workcell fell silent (no heartbeat for LINK_SILENT_S)
    monitor_slow_ticks: int = 0  # ticks the collision monitor lowered the planner's speed
    monitor_stop_ticks: int = 0  # ticks it stopped the robot (turning in place still allowed)
    tasks_received: int = 0
    tasks_applied: int = 0  # task ids taken up
    legs_done: int = 0  # tasks finished (loaded, unloaded, parked)


class AgentNode:
    """Node logic of robot_agent; see the module docstring."""

    watch_liveliness = True  # to end when the world goes away

    def __init__(self, config: AgentConfig, planner: PlannerLike, wall: Callable[[], float] = time.time) -> None:
        self.config = config
        self.planner = planner
        self._wall = wall  # stamps t_wall of what it sends
        rid = config.robot.id
        self.identity = keys.agent_identity(rid)
        self.sender = self.identity.name
        self.k_state = keys.robot_key(config.cell, rid, "state")
        self.k_sonar = keys.robot_key(config.cell, rid, "sonar")
        self.k_cmd = keys.robot_key(config.cell, rid, "cmd")
        self.k_report = keys.robot_key(config.cell, rid, "report")
        self.k_subgoal = keys.robot_key(config.cell, rid, "subgoal")
        self.k_tick = keys.sim_key(config.cell, "tick")
        self.k_tick_done = keys.sim_key(config.cell, "tick_done")
        self.k_route = keys.robot_key(config.cell, rid, "route")
        self.k_task = keys.robot_key(config.cell, rid, "task")
        self.k_beat = keys.WORKCELL.heartbeat_key(config.cell)  # the workcell is alive and reachable
        self._beat_at: float | None = None  # clock time of its last heartbeat
        self._silent = False
        self.downlink: ImpairedLink[Subgoal | Route | Task] = ImpairedLink(config.downlink, f"downlink/{rid}")
        self.counters = AgentCounters()
        self.done = False
        self.world_gone = False  # ended because the world went away
        self._seq = 0
        self._state: RobotState | None = None
        self._scan: SonarScan | None = None
        self._tick: Tick | None = None
        self._ticks = TickGuard(mode=config.mode, dt_s=config.dt_s)  # which ticks it believes
        self._acted_tick = -1
        self._workcell_done = -1
        self._expected_subgoals: dict[int, int] = {}  # tick -> subgoals the workcell sent us then
        self._arrived_subgoals: dict[int, int] = {}  # tick -> subgoals that arrived (raw, pre-link)
        self._held: Subgoal | None = None
        self._route: RouteFollower | None = None
        self._task: Task | None = None  # production: the leg it works on
        self._task_state = "none"  # none | driving | docking | done
        self._hold: tuple[float, float] | None = None  # production: where it waits with no leg to drive
        self._held_counted = False
        self._last_state_wall = 0.0  # [s] clock time of the last state (set by start)
        self._stopped_by_watchdog = False
        self._monitor: CollisionMonitor | None = None  # built for the ring of the first scan
        self._scans: deque[tuple[float, np.ndarray, float, float]] = deque()  # (t_sim, ranges, x, y), oldest first
        # set by the host (protocol.runtime): publishes at once, so the report leaves before the planner runs
        self.emit: Callable[[list[tuple[str, Message]]], None] | None = None

    # -- node interface ---------------------------------------------------------------------
    def patterns(self) -> list[str]:
        return [self.k_state, self.k_sonar, self.k_subgoal, self.k_route, self.k_task, self.k_tick, self.k_tick_done,
                self.k_beat]

    def start(self, now: float) -> list[tuple[str, Message]]:
        self._last_state_wall = now
        return []

    def on_alive(self, role: str, node_id: str, present: bool, now: float) -> list[tuple[str, Message]]:
        if role == keys.WORLD.role and not present and not self.done:
            log.warning("the world went away: stopping")  # no more ticks will come
            self.world_gone = True
            self.done = True
        return []

    def on_message(self, key: str, msg: Message, now: float) -> list[tuple[str, Message]]:
        if isinstance(msg, RobotState) and key == self.k_state:
            self._state = msg
            self._last_state_wall = now
            self._stopped_by_watchdog = False
        elif isinstance(msg, SonarScan) and key == self.k_sonar:
            if self.config.sonar_count is not None and len(msg.ranges) != self.config.sonar_count:
                self.counters.scans_refused += 1
                log.warning("scan of %d ranges refused (the ring has %d)", len(msg.ranges), self.config.sonar_count)
                return []
            self._scan = msg
        elif isinstance(msg, Subgoal) and key == self.k_subgoal:
            self._receive_subgoal(msg, now)
        elif isinstance(msg, Route) and key == self.k_route:
            self._receive_route(msg, now)
        elif isinstance(msg, Task) and key == self.k_task:
            self.counters.tasks_received += 1
            self._offer_downlink(msg, now)
        elif isinstance(msg, TickDone) and key == self.k_tick_done:
            self._workcell_done = max(self._workcell_done, msg.tick)
            rid = self.config.robot.id
            self._expected_subgoals[msg.tick] = msg.subgoals.get(rid, 0) + msg.routes.get(rid, 0) + msg.tasks.get(rid, 0)
        elif isinstance(msg, Heartbeat) and key == self.k_beat:
            if self._silent:
                log.info("the workcell is heard again after %.1f s", now - (self._beat_at or now))
            self._beat_at, self._silent = now, False
            return []
        elif isinstance(msg, Tick) and key == self.k_tick:
            why = self._ticks.check(msg, now)
            if why is not None:
                self.counters.refused += 1  # a jump, a step back or a clock the world does not keep
                log.warning("%s: refused", why)
                return []
            if self._tick is not None and msg.tick < self._tick.tick:  # anchored on the world again
                self._acted_tick = min(self._acted_tick, msg.tick - 1)
            self._tick = msg
            if msg.final:
                self.done = True
                return []
        else:
            return []
        return self._try_act(now)

    def _watch_link(self, now: float) -> None:
        """A workcell heard before and silent for LINK_SILENT_S: logged and counted, once."""
        if self._beat_at is not None and not self._silent and now - self._beat_at > LINK_SILENT_S:
            self._silent = True
            self.counters.link_silences += 1
            log.warning("no heartbeat from the workcell for %.1f s: driving on alone", now - self._beat_at)

    def on_timer(self, now: float) -> list[tuple[str, Message]]:
        self._watch_link(now)
        if (self.config.mode == "realtime" and not self._stopped_by_watchdog and self._state is not None
                and now - self._last_state_wall > STATE_TIMEOUT_S):
            self._stopped_by_watchdog = True
            self.counters.watchdog_stops += 1
            log.warning("no state for %.1f s: commanding zero speed", now - self._last_state_wall)
            return [(self.k_cmd, self._command(self._state.tick, 0.0, 0.0, None, None))]
        return []

    def next_wakeup(self) -> float | None:
        if self.config.mode == "realtime":
            return self._last_state_wall + STATE_TIMEOUT_S
        return None

    # -- logic ------------------------------------------------------------------------------
    def _next_seq(self) -> int:
        self._seq += 1
        return self._seq

    def _receive_subgoal(self, msg: Subgoal, now: float) -> None:
        self.counters.subgoals_received += 1
        self._offer_downlink(msg, now)

    def _receive_route(self, msg: Route, now: float) -> None:
        self.counters.routes_received += 1
        self._offer_downlink(msg, now)

    def _offer_downlink(self, msg: Subgoal | Route | Task, now: float) -> None:
        """A subgoal, route or task from the workcell enters the modem (from anyone else, or stamped
        later than the newest tick plus FUTURE_SLACK_S: dropped and counted)."""
        if msg.sender != self.config.workcell_id:
            self.counters.subgoals_unknown_sender += 1
            log.warning("%s from unknown sender %r dropped", msg.type, msg.sender)
            return
        newest = self._tick.t_sim if self._tick is not None else 0.0
        if msg.t_sim > newest + FUTURE_SLACK_S:
            self.counters.refused += 1
            log.warning("%s stamped t=%.1f s, ahead of the world (t=%.1f s), refused", msg.type, msg.t_sim, newest)
            return
        t_sent = msg.t_sim if self.config.mode == "lockstep" else now
        self._arrived_subgoals[msg.tick] = self._arrived_subgoals.get(msg.tick, 0) + 1
        self.downlink.offer(msg, t_sent)

    def _inside(self, x: float, y: float) -> bool:
        """Within the scenario's bounds, give or take BOUNDS_MARGIN_M."""
        xmin, ymin, xmax, ymax = self.config.bounds
        return xmin - BOUNDS_MARGIN_M <= x <= xmax + BOUNDS_MARGIN_M and ymin - BOUNDS_MARGIN_M <= y <= ymax + BOUNDS_MARGIN_M

    def _valid_subgoal(self, sg: Subgoal) -> bool:
        """Inside the scenario (with a margin), and a plan that starts near the advice's own time."""
        inside = self._inside
        if not inside(sg.x, sg.y) or not all(inside(px, py) for px, py in sg.plan_xy):
            self.counters.subgoals_invalid += 1
            log.warning("subgoal (%.2f, %.2f) or its plan far outside the scenario dropped", sg.x, sg.y)
            return False
        if sg.has_plan and sg.plan_t0 is not None and abs(sg.plan_t0 - sg.t_sim) > FUTURE_SLACK_S:
            self.counters.subgoals_invalid += 1
            log.warning("plan starting at t=%.1f s for advice of t=%.1f s dropped", sg.plan_t0, sg.t_sim)
            return False
        return True

    def _ready(self) -> bool:
        tick, state, scan = self._tick, self._state, self._scan
        if tick is None or state is None or scan is None:
            return False
        k = tick.tick
        if k <= self._acted_tick or state.tick != k or scan.tick != k:
            return False
        if self.config.mode == "lockstep" and tick.workcell and k > tick.workcell_since:
            # the workcell is done with k-1 and every subgoal it sent us for k-1 is here
            # (TickDone says how many), whatever order the messages arrived in
            if self._workcell_done < k - 1:
                return False
            return self._arrived_subgoals.get(k - 1, 0) >= self._expected_subgoals.get(k - 1, 0)
        return True

    def _try_act(self, now: float) -> list[tuple[str, Message]]:
        if not self._ready():
            return []
        assert self._tick is not None and self._state is not None and self._scan is not None
        tick, state = self._tick, self._state
        t = tick.t_sim
        self._acted_tick = tick.tick
        self.counters.ticks += 1
        for old in [j for j in self._expected_subgoals if j < tick.tick - 1]:
            self._expected_subgoals.pop(old, None)
            self._arrived_subgoals.pop(old, None)
        self._take_downlink(t if self.config.mode == "lockstep" else now, t)
        robot = self.config.robot
        running = state.status == "running"
        subgoal = self._held if running else None
        mode = "done" if not running else ("subgoal" if subgoal is not None else "goal")
        goal = self._update_task(state) if self.config.production else robot.goal
        task = self._task
        report = RobotReport(
            sender=self.sender, seq=self._next_seq(), t_sim=t, t_wall=self._wall(),
            robot_id=robot.id, tick=tick.tick, x=state.x, y=state.y, theta=state.theta,
            v=state.v, omega=state.omega, goal=goal, mode=mode,
            max_speed=robot.max_speed_mps, max_turn_rate=robot.max_turn_rate_radps,
            max_accel=robot.max_accel_mps2, radius=robot.radius_m,
            route_version=self._route.version if self._route is not None else 0,
            task_id=task.task_id if task is not None else 0, task_state=self._task_state,
            cargo=state.cargo, last_delivered=state.last_delivered,
        )
        # the report first, and at once when the host can: the workcell plans on it while the planner runs
        out: list[tuple[str, Message]] = [(self.k_report, report)]
        if self.emit is not None:
            self.emit(out)
            out = []
        ranges = np.asarray(self._scan.ranges, dtype=float)
        if running and self._standing(state, goal, subgoal):
            v, omega, pattern, target = 0.0, 0.0, None, None
        elif running:
            v, omega, pattern, target = self._steer(state, ranges, subgoal, t, goal)
            v, omega = self._guard(state, ranges, v, omega, t)
        else:
            v, omega, pattern, target = 0.0, 0.0, None, None
        if subgoal is not None:
            self.counters.subgoals_applied_ticks += 1
            if not self._held_counted:
                self.counters.subgoals_applied += 1
                self._held_counted = True
        sg_point = target if subgoal is not None else None  # the subgoal, or the point a held plan steered at
        cmd = self._command(tick.tick, v, omega, sg_point, pattern)
        if self.config.production:
            working = task is not None and task.kind != "park" and self._task_state != "done"
            cmd = cmd.model_copy(update={"job": state.cargo or (task.job_id if working and task else None),
                                         "dock": self._task_state == "docking"})
        return [*out, (self.k_cmd, cmd)]

    def _update_task(self, state: RobotState) -> tuple[float, float]:
        """Production: how far the held task is, from the world's own word (the load on board,
        the last one unloaded) and the distance to its station; the point to drive to (the task's,
        or where it waits when it has none)."""
        task, tol = self._task, self.config.goal_tolerance_m
        if task is not None and self._task_state in ("driving", "docking"):
            d = math.hypot(task.x - state.x, task.y - state.y)
            if ((task.kind == "pickup" and state.cargo == task.job_id)
                    or (task.kind == "dropoff" and state.last_delivered == task.job_id)
                    or (task.kind == "park" and d <= DOCK_FRACTION * tol)):
                self._task_state = "done"
                self.counters.legs_done += 1
                log.info("t=%.1f s: %s done", state.t_sim, " ".join(p for p in (task.kind, task.job_id, task.station) if p))
            elif d <= DOCK_FRACTION * tol:
                self._task_state = "docking"
            elif d > tol:
                self._task_state = "driving"
        if task is not None and self._task_state in ("driving", "docking"):
            self._hold = None
            return (task.x, task.y)
        if self._hold is None or self._held is not None:  # advice moves it (out of a robot's way): it waits there
            self._hold = (state.x, state.y)
        return self._hold

    def _standing(self, state: RobotState, goal: tuple[float, float], subgoal: Subgoal | None) -> bool:
        """Production: docked, or waiting where it stopped with no advice to move: zero command."""
        if not self.config.production:
            return False
        if self._task_state == "docking":
            return True
        waiting = self._task_state in ("none", "done") and subgoal is None
        return waiting and math.hypot(goal[0] - state.x, goal[1] - state.y) <= self.config.goal_tolerance_m

    def _take_downlink(self, link_now: float, t: float) -> None:
        """Take what the modem delivers by now: the newest subgoal and the newest route version."""
        for m in self.downlink.due(link_now):
            if isinstance(m, Task):
                if not self._inside(m.x, m.y):
                    self.counters.refused += 1
                    log.warning("task %d to (%.2f, %.2f), far outside the scenario, refused", m.task_id, m.x, m.y)
                elif self._task is None or m.task_id > self._task.task_id:
                    self._task, self._task_state = m, "driving"
                    self.counters.tasks_applied += 1
                    log.info("t=%.1f s: task %d: %s at (%.2f, %.2f)", t, m.task_id,
                             " ".join(p for p in (m.kind, m.job_id, m.station) if p), m.x, m.y)
            elif isinstance(m, Route):
                if self._route is None or m.version > self._route.version:
                    self._route = RouteFollower.of(m, self.config.route_lookahead_m)
                    self.counters.routes_applied += 1
            elif self._valid_subgoal(m) and (self._held is None or m.t_sim >= self._held.t_sim):
                self._held = m
                self._held_counted = False
        held = self._held
        if held is not None and min(held.valid_until, held.t_sim + self.config.max_subgoal_valid_s) < t:
            self.counters.subgoals_stale += 1
            self._held = None

    def _steer(self, state: RobotState, ranges: np.ndarray, subgoal: Subgoal | None,
               t: float, goal: tuple[float, float]) -> tuple[float, float, int | None, tuple[float, float]]:
        """The planner's command toward the subgoal (or along its plan), else along the held
        route (if it leads to ``goal``), else to the goal; and the point it steered at."""
        robot = self.config.robot
        goal_distance = math.hypot(goal[0] - state.x, goal[1] - state.y)
        route = self._route
        if route is not None and self.config.production and not route.leads_to(goal):
            route = None  # planned to an earlier leg's station
        cap, turn = None, None
        if subgoal is not None and subgoal.has_plan:
            assert subgoal.plan_t0 is not None and subgoal.plan_dt is not None
            target, cap = follow_plan(subgoal.plan_t0, subgoal.plan_dt, subgoal.plan_xy, subgoal.plan_v, t,
                                      state.x, state.y, robot.max_speed_mps)
            factor, turn = turn_first(target, state.x, state.y, state.theta)
            cap *= factor
        elif subgoal is not None:
            target, cap = (subgoal.x, subgoal.y), subgoal.advised_speed
        elif route is not None and t >= route.valid_from_s:
            # the route is advice like a subgoal: tracked crisply at top speed, the sonar avoidance
            # bending it and the braking and goal laws bounding the speed
            target, goal_distance = route.target(state.x, state.y)
            # turn towards it before driving off: full speed within ROUTE_TURN_FIRST_RAD / 2, none beyond
            # ROUTE_TURN_FIRST_RAD (and beyond ROUTE_TURN_FIRST_RAD / 2 the turn is its own, below)
            factor, turn = turn_first(target, state.x, state.y, state.theta, ROUTE_TURN_FIRST_RAD)
            cap = robot.max_speed_mps * factor
            self.counters.route_ticks += 1
        else:
            target = goal
        out = self.planner.step(
            ranges, (state.x, state.y, state.theta), target,
            robot.max_speed_mps, robot.max_turn_rate_radps, speed_cap_mps=cap, goal_distance_m=goal_distance,
        )
        v, omega = float(out.v_mps), float(out.omega_radps)
        # facing away from its plan or route: it turns towards it at once (at FINAL_TURN_GAIN), not as
        # the sonar avoidance would, which beside a wall may hardly turn at all and so never drive on
        if turn is not None:
            omega = max(-robot.max_turn_rate_radps, min(robot.max_turn_rate_radps, FINAL_TURN_GAIN * turn))
        if subgoal is None and not self.config.production and math.dist(target, goal) <= SAME_POINT_M:
            # steering at its goal itself: no faster than it can turn onto it (a goal abeam within
            # its turning circle is circled for good: random 307, 0.31 m off it at 0.46 m/s for 60 s)
            bearing = wrap_angle(math.atan2(goal[1] - state.y, goal[0] - state.x) - state.theta)
            v = min(v, turn_reach_speed(goal_distance, bearing, robot.max_turn_rate_radps))
        if self.config.production:  # it must come to rest at the station, not pass it at the goal speed
            decel = APPROACH_DECEL_FRAC * (robot.max_accel_mps2 or APPROACH_DECEL_MPS2)
            v = min(v, math.sqrt(2.0 * decel * max(0.0, goal_distance - 0.5 * DOCK_FRACTION * self.config.goal_tolerance_m)))
            if subgoal is None and math.hypot(goal[0] - state.x, goal[1] - state.y) < FINAL_APPROACH_M:
                # the last metre: face the station, then roll in (a sonar planner at low speed can
                # circle a point beside a wall for good); the collision monitor still guards the speed
                err = wrap_angle(math.atan2(goal[1] - state.y, goal[0] - state.x) - state.theta)
                omega = max(-robot.max_turn_rate_radps, min(robot.max_turn_rate_radps, FINAL_TURN_GAIN * err))
                v *= max(0.0, 1.0 - abs(err) / ROUTE_TURN_FIRST_RAD)
        return v, omega, out.pattern, (float(target[0]), float(target[1]))

    def _guard(self, state: RobotState, ranges: np.ndarray, v: float, omega: float, t: float) -> tuple[float, float]:
        """The planner's command through the collision monitor (when on), counting what it did."""
        cfg = self.config.collision_monitor
        if cfg is None:
            return v, omega
        if self._monitor is None or self._monitor.sensor_count != ranges.size:
            robot = self.config.robot
            self._monitor = CollisionMonitor(cfg, sensor_angles(ranges.size), robot.radius_m,
                                             self.config.sonar_max_range_m, robot.max_accel_mps2,
                                             self.config.sonar_min_range_m)
        prev = self._rate_reference(t, ranges.size)
        self._scans.append((t, ranges, state.x, state.y))
        planned = self._held is not None and self._held.has_plan  # the workcell times the way past vehicles
        if prev is None:
            out = self._monitor.limit(ranges, v, omega, state.v, brake_only=planned)
        else:
            t0, r0, x0, y0 = prev
            dt = t - t0
            out = self._monitor.limit(ranges, v, omega, state.v, prev_ranges_m=r0, dt_s=dt,
                                      own_speed_mps=math.hypot(state.x - x0, state.y - y0) / dt, brake_only=planned)
        if out.action == "slow":
            self.counters.monitor_slow_ticks += 1
        elif out.action == "stop":
            self.counters.monitor_stop_ticks += 1
        if out.action != "none":
            log.debug("collision monitor: %s, v %.2f -> %.2f m/s (contact in %.2f s)", out.action, v, out.v_mps,
                      out.time_to_contact_s)
        return out.v_mps, out.omega_radps

    def _rate_reference(self, t: float, count: int) -> tuple[float, np.ndarray, float, float] | None:
        """The newest scan at least ``range_rate_baseline_s`` old (older ones dropped), None if none."""
        cfg = self.config.collision_monitor
        assert cfg is not None
        scans, old = self._scans, cfg.range_rate_baseline_s - TIME_TOL_S
        while len(scans) > 1 and t - scans[1][0] >= old:
            scans.popleft()
        if scans and t - scans[0][0] >= old and scans[0][1].size == count:
            return scans[0]
        return None

    def _command(self, tick: int, v: float, omega: float, subgoal: tuple[float, float] | None,
                 pattern: int | None) -> VelocityCommand:
        t = self._tick.t_sim if self._tick is not None else 0.0
        return VelocityCommand(
            sender=self.sender, seq=self._next_seq(), t_sim=t, t_wall=self._wall(), robot_id=self.config.robot.id,
            tick=tick, v=v, omega=omega, subgoal=subgoal, planner=self.planner.name, pattern=pattern,
        )

    def stats(self) -> dict[str, Any]:
        return {"robot_id": self.config.robot.id, "planner": self.planner.name,
                "downlink": self.downlink.stats.as_dict(), **self.counters.__dict__,
                "last_tick": self._tick.tick if self._tick is not None else None, "world_gone": self.world_gone,
                "tick_reanchors": self._ticks.reanchors}
