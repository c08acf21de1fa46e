"""The world: robots, moving obstacles and walls advanced one control tick at a time.

Gymnasium-like: build a :class:`World` from a :class:`~cell.scenario.Scenario`, read
``robot_states()`` / ``sonar(id)``, call ``step(commands)`` until ``done``. The world owns one
``np.random.Generator`` (sonar noise), so the same seed gives the same trajectory.

Example:
    world = World(load_scenario("table1"), seed=0)
    events = world.step({"amr1": Command(0.3, 0.0)})
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import TextIO

import numpy as np

from cell.geometry import point_segment_distances, unicycle_step
from cell.motion import obstacle_state
from cell.routing import job_cycle_times, route_lengths
from cell.scenario import Scenario
from world_sim.docking import JobBook
from world_sim.kinematics import clip_command
from world_sim.recorder import TrajectoryRecorder
from world_sim.sonar import add_noise, cast_ring

__all__ = [
    "CONTACT_TOL_M",
    "Command",
    "Event",
    "ObstacleTruth",
    "RobotTruth",
    "World",
]

CULL_ABOVE = 256  # wall segments: above this many, only those near a robot are cast and measured
CONTACT_TOL_M = 1e-9  # [m] boundaries closer than this count as touching (a collision)
TIME_TOL_S = 1e-9  # [s] slack when comparing tick * dt with the duration
WALL_ID = "wall"


@dataclass(frozen=True)
class Command:
    """One tick's command for a robot; ``subgoal`` [m] is what the agent steered at (recorded)."""

    v_mps: float
    omega_radps: float
    subgoal: tuple[float, float] | None = None
    job: str | None = None  # the transport job the robot works on
    dock: bool = False  # it stands at that job's station to load or unload


@dataclass(frozen=True)
class RobotTruth:
    """Ground-truth robot state; ``status`` is running, reached, collision or timeout."""

    id: str
    x: float  # [m]
    y: float  # [m]
    theta: float  # [rad]
    v: float  # [m/s]
    omega: float  # [rad/s]
    status: str
    cargo: str | None = None  # the job on board
    last_delivered: str | None = None
    dock_s: float = 0.0  # [s] docked so far for the load or unload under way


@dataclass(frozen=True)
class ObstacleTruth:
    """Ground-truth moving obstacle state."""

    id: str
    x: float  # [m]
    y: float  # [m]
    vx: float  # [m/s]
    vy: float  # [m/s]
    radius: float  # [m]


@dataclass(frozen=True)
class Event:
    """Something that happened to a robot at time ``t`` [s] at ``(x, y)`` [m]."""

    t: float
    kind: str  # 'collision' | 'reached' | 'timeout' | 'loaded' | 'delivered' (other_id: the job)
    robot_id: str
    other_id: str | None
    x: float
    y: float


class World:
    """Robots (unicycles) among moving obstacles and static walls, stepped by ``dt``.

    Args:
        scenario: Validated scenario (SI).
        seed: Sensor-noise seed; overrides ``scenario.seed`` when given.
    """

    def __init__(self, scenario: Scenario, seed: int | None = None) -> None:
        self.scenario = scenario
        self.seed = scenario.seed if seed is None else int(seed)
        self._rng = np.random.default_rng(self.seed)
        self._dt = scenario.dt_s
        self._segments = scenario.wall_segments()  # (K, 4) [m], fixed
        lo, hi = np.minimum(self._segments[:, :2], self._segments[:, 2:]), np.maximum(self._segments[:, :2],
                                                                                       self._segments[:, 2:])
        self._seg_box = np.hstack((lo, hi))  # (K, 4) [xmin, ymin, xmax, ymax] of each segment
        self._robots = scenario.robots
        self._index = {r.id: i for i, r in enumerate(self._robots)}
        n = len(self._robots)
        self._pose = np.array([[*r.start, r.heading_rad] for r in self._robots], dtype=float)
        self._pose = self._pose.reshape(n, 3)
        self._radius = np.array([r.radius_m for r in self._robots])
        self._v = np.zeros(n)
        self._omega = np.zeros(n)
        self._status = ["running"] * n
        self._last_cmd = [Command(0.0, 0.0)] * n
        self._cmd: list[Command | None] = [None] * n  # command received this tick
        self._events: list[Event] = []
        self._recorder = TrajectoryRecorder()
        self._path_m = np.zeros(n)
        self._min_clear = np.full(n, np.inf)
        self._subgoal_ticks = [0] * n
        self._episodes = [0] * n
        self._prev_subgoal = [False] * n
        self._reached_t: list[float | None] = [None] * n
        self.tick = 0
        self._routes_m: list[float | None] | None = None
        self.jobs = JobBook(scenario) if scenario.has_jobs else None  # production: the loads and their times
        self._bound_per_h: float | None = None
        self._refresh()

    # ------------------------------------------------------------------ state

    @property
    def t(self) -> float:
        """Sim time [s], ``tick * dt`` (never accumulated)."""
        return self.tick * self._dt

    @property
    def done(self) -> bool:
        """True when no robot is still running."""
        return all(s != "running" for s in self._status)

    def robot_states(self) -> dict[str, RobotTruth]:
        """Ground truth of every robot, keyed by id."""
        jobs = self.jobs
        return {
            r.id: RobotTruth(
                r.id,
                *map(float, self._pose[i]),
                float(self._v[i]),
                float(self._omega[i]),
                self._status[i],
                *((jobs.cargo(r.id), jobs.last_delivered(r.id), jobs.docked_s(r.id)) if jobs is not None else ()),
            )  # fmt: skip
            for i, r in enumerate(self._robots)
        }

    def obstacle_states(self) -> list[ObstacleTruth]:
        """Ground truth of every moving obstacle at the current tick."""
        return [
            ObstacleTruth(o.id, *map(float, self._obs[j, :4]), o.radius_m)
            for j, o in enumerate(self.scenario.obstacles)
        ]

    def sonar(self, robot_id: str) -> np.ndarray:
        """Noisy ``(S,)`` sonar ranges [m] of ``robot_id`` at the current tick (cached)."""
        return self._sonar[self._index[robot_id]].copy()

    def clearance(self, robot_id: str) -> float:
        """Smallest gap [m] between the robot's boundary and any other (walls, obstacles,
        other robots); negative when overlapping, ``inf`` in an empty world."""
        return float(self._gaps(self._index[robot_id])[0])

    # ------------------------------------------------------------------ internals

    def _circles(self, skip: int | None = None) -> np.ndarray:
        """``(M, 3)`` [x, y, r] of obstacles and robots (except robot ``skip``)."""
        keep = np.arange(len(self._robots)) != skip
        robots = np.column_stack((self._pose[keep, :2], self._radius[keep]))
        return np.vstack((self._obs[:, [0, 1, 4]], robots))

    def _near(self, i: int, reach_m: float) -> np.ndarray:
        """The wall segments whose bounding box comes within ``reach_m`` of robot ``i`` (all of
        them in a small layout: a large one is culled, so 100,000 walls cost what the nearby do)."""
        if self._segments.shape[0] <= CULL_ABOVE:
            return self._segments
        x, y = self._pose[i, 0], self._pose[i, 1]
        b = self._seg_box
        near = (b[:, 2] >= x - reach_m) & (b[:, 0] <= x + reach_m) & (b[:, 3] >= y - reach_m) & (b[:, 1] <= y + reach_m)
        return self._segments[near]

    def _gaps(self, i: int) -> tuple[float, str | None]:
        """Smallest boundary gap [m] of robot ``i`` and the id of what it is closest to."""
        p, r = self._pose[i, :2], self._radius[i]
        best, who = math.inf, None
        if self._segments.shape[0]:
            reach = self.scenario.sonar.max_range_m + r
            near = self._near(i, reach)
            d = float(point_segment_distances(p, near).min()) if near.shape[0] else math.inf
            if d > reach and near is not self._segments:  # none near: the nearest wall is farther
                d = float(point_segment_distances(p, self._segments).min())
            best, who = d - r, WALL_ID
        for j, o in enumerate(self.scenario.obstacles):
            g = math.hypot(*(self._obs[j, :2] - p)) - r - o.radius_m
            if g < best:
                best, who = g, o.id
        for k, other in enumerate(self._robots):
            if k != i:
                g = math.hypot(*(self._pose[k, :2] - p)) - r - other.radius_m
                if g < best:
                    best, who = g, other.id
        return best, who

    def _refresh(self) -> None:
        """Obstacles, clearances and sonar for the current tick, then record its rows."""
        t = self.t
        specs = self.scenario.obstacles
        self._obs = np.zeros((len(specs), 5))  # [x, y, vx, vy, r]
        for j, o in enumerate(specs):
            self._obs[j] = (*obstacle_state(o, t), o.radius_m)
        self._clear = [self._gaps(i) for i in range(len(self._robots))]
        for i, (gap, _) in enumerate(self._clear):
            self._min_clear[i] = min(self._min_clear[i], gap)
        spec = self.scenario.sonar
        self._sonar = []
        for i in range(len(self._robots)):  # fixed order -> fixed RNG draws
            near = self._near(i, spec.max_range_m + self._radius[i])  # beyond max range nothing is seen
            true = cast_ring(self._pose[i], self._radius[i], spec, near, self._circles(i))
            self._sonar.append(add_noise(true, spec, self._rng))
        self._record()

    def _record(self) -> None:
        tick, t = self.tick, self.t
        for i, r in enumerate(self._robots):
            cmd = self._cmd[i]
            command = None if cmd is None else (cmd.v_mps, cmd.omega_radps, cmd.subgoal)
            self._recorder.robot(tick, t, r.id, self._pose[i], self._v[i], self._omega[i], command,
                                 self._clear[i][0], self._status[i])
        for j, o in enumerate(self.scenario.obstacles):
            self._recorder.obstacle(tick, t, o.id, *self._obs[j, :4])

    def _event(self, kind: str, i: int, other: str | None) -> Event:
        ev = Event(self.t, kind, self._robots[i].id, other, *map(float, self._pose[i, :2]))
        self._events.append(ev)
        return ev

    # ------------------------------------------------------------------ step

    def step(self, commands: Mapping[str, Command]) -> list[Event]:
        """Apply one tick of commands, move everything by ``dt`` and detect events.

        Missing commands reuse the robot's last one; robots that collided or reached their
        goal stay stopped and ignore commands. Collisions (touching counts) are checked after
        integration, then goals, then the time limit.

        Returns:
            Events of this tick (also kept for :meth:`summary`).
        """
        dt = self._dt
        for i, r in enumerate(self._robots):
            if self._status[i] != "running":
                self._cmd[i] = None
                self._v[i] = self._omega[i] = 0.0
                continue
            cmd = commands.get(r.id, self._last_cmd[i])
            self._last_cmd[i] = self._cmd[i] = cmd
            v, w = clip_command(cmd.v_mps, cmd.omega_radps, float(self._v[i]), r, dt)
            self._pose[i] = unicycle_step(self._pose[i], v, w, dt)
            self._v[i], self._omega[i] = v, w
            self._path_m[i] += v * dt  # arc length of an exact unicycle step
            has_sub = cmd.subgoal is not None
            self._subgoal_ticks[i] += has_sub
            self._episodes[i] += has_sub and not self._prev_subgoal[i]
            self._prev_subgoal[i] = has_sub
        self.tick += 1
        running = [s == "running" for s in self._status]
        self._refresh_obstacles_only()
        events: list[Event] = []
        for i, r in enumerate(self._robots):
            if not running[i]:
                continue
            gap, who = self._gaps(i)
            if gap <= CONTACT_TOL_M:
                self._status[i] = "collision"
                events.append(self._event("collision", i, who))
                # A robot it hit that is still running collides too (same tick, same contact).
                k = self._index.get(who or "")
                if k is not None and running[k] and self._status[k] == "running":
                    self._status[k] = "collision"
                    events.append(self._event("collision", k, r.id))
        if self.jobs is not None:
            events += self._jobs_step(running)
        else:
            for i, r in enumerate(self._robots):
                if self._status[i] == "running" and math.dist(self._pose[i, :2], r.goal) <= (
                    self.scenario.goal_tolerance_m
                ):
                    events.append(self._reach(i))
        if self.t >= self.scenario.duration_s - TIME_TOL_S:
            for i in range(len(self._robots)):
                if self._status[i] == "running":
                    self._status[i] = "timeout"
                    events.append(self._event("timeout", i, None))
        for i in range(len(self._robots)):
            if self._status[i] in ("collision", "reached"):
                self._v[i] = self._omega[i] = 0.0
        self._refresh()
        return events

    def _jobs_step(self, running: list[bool]) -> list[Event]:
        """Loads and unloads of this tick; once every job is delivered (or lost on a robot that
        stopped) the run is over and every robot still running has done its part (reached)."""
        assert self.jobs is not None
        events = []
        for i, r in enumerate(self._robots):
            cmd = self._cmd[i]
            if not running[i] or self._status[i] != "running" or cmd is None:
                continue
            x, y, _ = self._pose[i]
            for kind, job in self.jobs.step(self.t, self._dt, r.id, float(x), float(y), float(self._v[i]),
                                            cmd.job, cmd.dock):
                events.append(self._event(kind, i, job))
        if self.jobs.settled({r.id for i, r in enumerate(self._robots) if self._status[i] == "running"}):
            # every job delivered (or lost with a robot that stopped): the shift is over
            events += [self._reach(i) for i in range(len(self._robots)) if self._status[i] == "running"]
        return events

    def _reach(self, i: int) -> Event:
        self._status[i] = "reached"
        self._reached_t[i] = self.t
        return self._event("reached", i, None)

    def _refresh_obstacles_only(self) -> None:
        t = self.t
        for j, o in enumerate(self.scenario.obstacles):
            self._obs[j] = (*obstacle_state(o, t), o.radius_m)

    # ------------------------------------------------------------------ records

    def stream_trajectory(self, fh: TextIO) -> None:
        """Write trajectory.csv to ``fh`` as the world steps (the rows so far first)."""
        self._recorder.stream_to(fh)

    def trajectory_rows(self) -> list[dict]:
        """One row per tick per robot and per obstacle (tick 0 and after every step)."""
        return list(self._recorder.rows)

    @property
    def events(self) -> list[Event]:
        """All events so far, in order."""
        return list(self._events)

    def _route_lengths(self) -> list[float | None]:
        """Shortest collision-free route [m] of each robot (``cell.routing.route_lengths``), computed once."""
        if self._routes_m is None:
            self._routes_m = route_lengths(self.scenario)
        return self._routes_m

    def summary(self) -> dict:
        """Per-robot outcome and metrics plus run totals (a robot still running reports
        ``'running'``)."""
        robots = {}
        routes = self._route_lengths()
        for i, r in enumerate(self._robots):
            straight = math.dist(r.start, r.goal)  # [m]
            route = routes[i]
            robots[r.id] = {
                "outcome": self._status[i],
                "time_to_goal_s": self._reached_t[i],
                "path_length_m": float(self._path_m[i]),
                "min_clearance_m": float(self._min_clear[i]),
                "collisions": [
                    {"t": e.t, "other_id": e.other_id, "x": e.x, "y": e.y}
                    for e in self._events
                    if e.kind == "collision" and e.robot_id == r.id
                ],
                "interventions": self._subgoal_ticks[i],
                "subgoal_episodes": self._episodes[i],
                "lower_bound_s": None if route is None else route / r.max_speed_mps,
                "straight_lower_bound_s": straight / r.max_speed_mps,
            }
        status = self._status
        if "collision" in status:
            outcome = "collision"
        elif all(s == "reached" for s in status):
            outcome = "reached"
        elif "running" in status:
            outcome = "running"
        else:
            outcome = "timeout"
        out = {"ticks": self.tick, "sim_time_s": self.t, "outcome": outcome, "robots": robots}
        if self.jobs is not None:
            out["production"] = self.jobs.summary(self.t, {r.id: float(self._path_m[i]) for i, r in enumerate(self._robots)},
                                                  self._throughput_bound())
        return out

    def _throughput_bound(self) -> float | None:
        """[jobs/h] each robot doing jobs back to back with the floor to itself (``job_cycle_times``)."""
        if self._bound_per_h is None and self.jobs is not None:
            total = 0.0
            for cycles in job_cycle_times(self.scenario).values():
                if not cycles or None in cycles:
                    return None
                total += 3600.0 * len(cycles) / sum(c for c in cycles if c is not None)
            self._bound_per_h = total
        return self._bound_per_h
