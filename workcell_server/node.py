"""The workcell computer as a bus node: robot reports (over the impaired link) and obstacle tracks
in; collision indices every tick; virtual subgoals (over the link) out when coordination is on.

Lockstep: it works on tick k once it holds the world's Tick k and every obstacle's track of tick k
and the report of tick k from every robot (each is *offered* to that robot's uplink, which decides
whether and when it is delivered), then publishes its subgoals and finally ``TickDone`` k.
Real time: it works on every tick as it comes, with whatever the link has delivered by then.

    node = WorkcellNode(WorkcellNodeConfig(cell="cell1"), planner=None)   # None: monitor only
    outputs = node.on_message(key, msg, now)
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numpy as np

from cell.route_prediction import predict as predict_along_route
from cell.routing import free_reach
from cell.scenario import ObstacleSpec
from protocol import keys
from protocol.clock import FUTURE_SLACK_S, TickGuard
from protocol.link import ImpairedLink, LinkImpairment, LinkStats, derive_seed
from protocol.messages import (
    MAX_PLAN_POINTS,
    Message,
    ObstacleTracks,
    RobotReport,
    Route,
    Subgoal,
    Task,
    Tick,
    TickDone,
)
from workcell_server.collision_index import collision_index
from workcell_server.deadlock import DeadlockGuard
from workcell_server.dispatch import Dispatcher, FleetRobot
from workcell_server.episodes import EpisodeGrouper
from workcell_server.patrol import PatrolLearner
from workcell_server.routes import RobotSituation, RouteManager
from workcell_server.views import Decision, MoverView, RobotView

log = logging.getLogger(__name__)
AGE_EWMA = 0.2  # smoothing of the measured report age (the link delay estimate)
MAX_COMPENSATION_S = 0.5  # [s] the link delay advice is compensated for, at most
SUBGOAL_CLEARANCE_M = 0.05  # [m] beyond the robot's radius: an avoidance subgoal never leads into a wall


@dataclass(frozen=True)
class WorkcellNodeConfig:
    cell: str
    mode: str = "lockstep"
    uplink: LinkImpairment = field(default_factory=LinkImpairment)
    dt_s: float | None = None  # [s] the scenario's step: a tick of another is refused (None: the first tick's)


class _Track(NamedTuple):
    """One obstacle's row of an ObstacleTracks message."""

    obstacle_id: str
    t_sim: float
    tick: int
    x: float
    y: float
    vx: float
    vy: float
    radius: float


@dataclass
class MinIndex:
    c_s: float = math.inf
    t_s: float | None = None
    robot_id: str | None = None


class WorkcellNode:
    """Node logic of workcell_server; see the module docstring."""

    identity = keys.WORKCELL
    sender = keys.WORKCELL.name
    watch_liveliness = True  # to end when the world goes away

    def __init__(self, config: WorkcellNodeConfig, planner: Any | None, wall: Callable[[], float] = time.time,
                 routes: RouteManager | None = None, known_routes: dict[str, ObstacleSpec] | None = None,
                 dispatcher: Dispatcher | None = None) -> None:
        self.config = config
        self.dispatcher = dispatcher  # production: gives the robots their transport jobs, leg by leg
        self.deadlocks: DeadlockGuard | None = None  # production: robots that block each other
        if dispatcher is not None:
            layout = routes.layout if routes is not None else None
            self.deadlocks = DeadlockGuard(None if layout is None else (
                lambda a, b, r: free_reach(layout, a, b, r + SUBGOAL_CLEARANCE_M)))
        self._yielding: dict[str, float] = {}  # robot id -> sim time its yield ends (no other advice till then)
        self._wrecks: set[str] = set()  # production: robots that stopped for good, blocked in the routes
        self.planner = planner
        self.routes = routes  # None: the workcell does not know the layout (the paper's workcell)
        self.known_routes = known_routes or {}  # vehicles whose routes it knows: predicted along them
        self.detours: dict[str, int] = {}  # robot id -> detour subgoals sent
        self._wall = wall  # stamps t_wall of what it sends
        self.k_tick = keys.sim_key(config.cell, "tick")
        self.k_tracks = keys.sim_key(config.cell, "tracks")
        self.k_done = keys.sim_key(config.cell, "tick_done")
        self.done = False
        self.world_gone = False  # ended because the world went away
        self._seq = 0
        self._tick: Tick | None = None
        self._ticks = TickGuard(mode=config.mode, dt_s=config.dt_s)  # which ticks it believes
        self._worked_tick = -1
        self._raw_tick: dict[str, int] = {}  # robot id -> latest raw report tick seen
        self._uplinks: dict[str, ImpairedLink[RobotReport]] = {}
        self._robots: dict[str, RobotReport] = {}  # delivered reports
        self._tracks: dict[str, _Track] = {}  # obstacle id -> its newest track
        self.patrols = PatrolLearner()  # patrols learned from the tracks of vehicles whose routes it does not know
        self._age_est_s: float | None = None
        self.min_index: dict[str, MinIndex] = {}
        self.interventions: dict[str, int] = {}  # robot id -> subgoals sent
        self.caused_by: dict[str, int] = {}  # obstacle id -> subgoals sent against it
        self.episodes = EpisodeGrouper()  # intervention episodes of the subgoals sent
        self._triggered: dict[str, bool] = {}
        self.ticks = 0
        self.left_out = 0  # lockstep ticks it was left out of: answered, not worked
        self.refused = 0  # impossible messages: a track under a robot's id, a tick jump, a stamp from the future
        self.age_sum_s = 0.0
        self.age_max_s = 0.0
        self.age_count = 0

    # -- node interface ---------------------------------------------------------------------
    def patterns(self) -> list[str]:
        c = self.config.cell
        return [keys.robot_pattern(c, "*", "report"), self.k_tracks, self.k_tick]

    def start(self, now: float) -> list[tuple[str, Message]]:
        return []

    def on_alive(self, role: str, node_id: str, present: bool, now: float) -> list[tuple[str, Message]]:
        if role == keys.WORLD.role and not present and not self.done:
            log.warning("the world went away: stopping")  # no more ticks will come
            self.world_gone = True
            self.done = True
        return []

    def on_timer(self, now: float) -> list[tuple[str, Message]]:
        return []

    def next_wakeup(self) -> float | None:
        return None

    def on_message(self, key: str, msg: Message, now: float) -> list[tuple[str, Message]]:
        if isinstance(msg, (RobotReport, ObstacleTracks)) and self._from_the_future(msg):
            return []
        if isinstance(msg, RobotReport):
            if key != keys.robot_key(self.config.cell, msg.robot_id, "report"):
                return []
            link = self._uplinks.get(msg.robot_id)
            if link is None:
                link = ImpairedLink(self.config.uplink, f"uplink/{msg.robot_id}")
                self._uplinks[msg.robot_id] = link
            link.offer(msg, msg.t_sim if self.config.mode == "lockstep" else now)
            self._raw_tick[msg.robot_id] = max(self._raw_tick.get(msg.robot_id, -1), msg.tick)
        elif isinstance(msg, ObstacleTracks) and key == self.k_tracks:
            robots = set(self._robots) | set(self._tick.robots if self._tick is not None else ())
            for i, oid in enumerate(msg.ids):
                if oid in robots:  # a robot is no obstacle of its own: a forged or broken track
                    self.refused += 1
                    log.warning("track of %r refused: that is a robot's id", oid)
                    continue
                self._tracks[oid] = _Track(oid, msg.t_sim, msg.tick, msg.x[i], msg.y[i], msg.vx[i], msg.vy[i],
                                           msg.radius[i])
                if oid not in self.known_routes:
                    self.patrols.observe(oid, msg.t_sim, msg.x[i], msg.y[i], msg.vx[i], msg.vy[i], msg.radius[i])
        elif isinstance(msg, Tick) and key == self.k_tick:
            why = self._ticks.check(msg, now)
            if why is not None:
                self.refused += 1
                log.warning("%s: refused", why)
                return []
            if self._tick is not None and msg.tick < self._tick.tick:  # anchored on the world again
                self._worked_tick = min(self._worked_tick, msg.tick - 1)
            self._tick = msg
            if msg.final:
                self.done = True
                return []
        else:
            return []
        return self._try_work(now)

    # -- logic ------------------------------------------------------------------------------
    def _from_the_future(self, msg: RobotReport | ObstacleTracks) -> bool:
        """Stamped later than the newest tick by more than FUTURE_SLACK_S: refused and counted.
        (Before the first tick there is nothing to check against; the bus's access control is.)"""
        if self._tick is None or msg.t_sim <= self._tick.t_sim + FUTURE_SLACK_S:
            return False
        self.refused += 1
        log.warning("%s stamped t=%.1f s, ahead of the world (t=%.1f s), refused", msg.type, msg.t_sim,
                    self._tick.t_sim)
        return True

    def _next_seq(self) -> int:
        self._seq += 1
        return self._seq

    def _ready(self) -> bool:
        tick = self._tick
        if tick is None or tick.tick <= self._worked_tick:
            return False
        if self.config.mode == "lockstep":
            # everything of tick k, whatever order it arrived in: every report and every track
            return all(self._raw_tick.get(r, -1) >= tick.tick for r in tick.robots) and all(
                o in self._tracks and self._tracks[o].tick >= tick.tick for o in tick.obstacles)
        return True

    def _try_work(self, now: float) -> list[tuple[str, Message]]:
        if not self._ready():
            return []
        assert self._tick is not None
        tick = self._tick
        t = tick.t_sim
        self._worked_tick = tick.tick
        if self.config.mode == "lockstep" and not tick.workcell:
            # left out (it was frozen or late): nobody waits for this tick's advice, so it only
            # says it is done; it works off the ticks it missed at once and rejoins caught up
            self.left_out += 1
            return [self._done(t, tick.tick, [])]
        self.ticks += 1
        link_now = t if self.config.mode == "lockstep" else now
        for rid, link in self._uplinks.items():
            for rep in link.due(link_now):
                prev = self._robots.get(rid)
                if prev is None or rep.t_sim >= prev.t_sim:
                    self._robots[rid] = rep
        # the Tick's robot order, not arrival order: the same run plans the same way every time
        order = {rid: i for i, rid in enumerate(tick.robots)}
        self._robots = dict(sorted(self._robots.items(), key=lambda kv: (order.get(kv[0], len(order)), kv[0])))
        for rep in self._robots.values():
            age = max(0.0, t - rep.t_sim)
            self.age_sum_s += age
            self.age_count += 1
            self.age_max_s = max(self.age_max_s, age)
            self._age_est_s = age if self._age_est_s is None else (1 - AGE_EWMA) * self._age_est_s + AGE_EWMA * age
        out: list[tuple[str, Message]] = self._plan(t, tick) if self._robots else []
        if self.routes is not None and self._robots:
            out += self._guide(t, tick, {m.robot_id for _, m in out if isinstance(m, Subgoal)})
        if self.dispatcher is not None and self._robots:
            out += self._dispatch(t, tick)
        out.append(self._done(t, tick.tick, out))
        return out

    def _done(self, t: float, k: int, sent: list[tuple[str, Message]]) -> tuple[str, Message]:
        """The TickDone of tick ``k``, saying how many subgoals, routes and tasks it ``sent`` each robot."""
        counts: dict[type, dict[str, int]] = {Subgoal: {}, Route: {}, Task: {}}
        for _, m in sent:
            per = counts[type(m)]
            per[m.robot_id] = per.get(m.robot_id, 0) + 1
        return (self.k_done, TickDone(sender=self.sender, seq=self._next_seq(), t_sim=t, t_wall=self._wall(), tick=k,
                                      subgoals=counts[Subgoal], routes=counts[Route], tasks=counts[Task]))

    def _dispatch(self, t: float, tick: Tick) -> list[tuple[str, Message]]:
        """The robots' next legs of work (new and not yet held ones) as Task messages."""
        assert self.dispatcher is not None
        fleet = [FleetRobot(id=r.robot_id, t_s=r.t_sim, x=r.x, y=r.y, task_id=r.task_id, task_state=r.task_state,
                            cargo=r.cargo, last_delivered=r.last_delivered, max_speed_mps=r.max_speed,
                            radius_m=r.radius, running=r.mode != "done", goal=r.goal) for r in self._robots.values()]
        out: list[tuple[str, Message]] = [(keys.robot_key(self.config.cell, o.robot_id, "task"), Task(
            sender=self.sender, seq=self._next_seq(), t_sim=t, t_wall=self._wall(), robot_id=o.robot_id,
            tick=tick.tick, task_id=o.task_id, kind=o.kind, job_id=o.job_id, station=o.station, x=o.x, y=o.y,
            dwell_s=o.dwell_s)) for o in self.dispatcher.update(t, fleet)]
        assert self.deadlocks is not None
        for y in self.deadlocks.update(t, fleet):
            self._yielding[y.robot_id] = y.valid_until_s
            out.append((keys.robot_key(self.config.cell, y.robot_id, "subgoal"), Subgoal(
                sender=self.sender, seq=self._next_seq(), t_sim=t, t_wall=self._wall(), robot_id=y.robot_id,
                tick=tick.tick, x=y.x, y=y.y, advised_speed=y.advised_speed_mps, valid_until=y.valid_until_s,
                target_id=y.other_id)))
        return out

    def _guide(self, t: float, tick: Tick, advised: set[str]) -> list[tuple[str, Message]]:
        """Routes to (re)send and detours for stalled robots (the layout-aware workcell)."""
        assert self.routes is not None
        if self.dispatcher is not None:  # production: a robot that stopped (a collision) stays where it is
            for r in self._robots.values():
                if r.mode == "done" and r.robot_id not in self._wrecks:
                    self._wrecks.add(r.robot_id)
                    self.routes.block(r.robot_id, r.x, r.y, r.radius, t)
        situations = [RobotSituation(id=r.robot_id, t_s=r.t_sim, x=r.x, y=r.y, goal=r.goal, radius_m=r.radius,
                                     max_speed_mps=r.max_speed, route_version=r.route_version,
                                     advised=r.mode == "subgoal" or r.robot_id in advised, done=r.mode == "done")
                      for r in self._robots.values()]
        plans, detours = self.routes.update(t, situations)
        out: list[tuple[str, Message]] = []
        for p in plans:
            out.append((keys.robot_key(self.config.cell, p.robot_id, "route"), Route(
                sender=self.sender, seq=self._next_seq(), t_sim=t, t_wall=self._wall(), robot_id=p.robot_id,
                tick=tick.tick, version=p.version, valid_from=t, goal=p.goal, waypoints=p.waypoints,
                reason=p.reason)))
        for d in detours:
            self.detours[d.robot_id] = self.detours.get(d.robot_id, 0) + 1
            out.append((keys.robot_key(self.config.cell, d.robot_id, "subgoal"), Subgoal(
                sender=self.sender, seq=self._next_seq(), t_sim=t, t_wall=self._wall(), robot_id=d.robot_id,
                tick=tick.tick, x=d.x, y=d.y, advised_speed=d.advised_speed_mps, valid_until=d.valid_until_s)))
        return out

    def effect_time(self, t: float, dt: float) -> float:
        """When advice sent now takes effect: the next tick after the estimated link delay, the
        delay counted up to MAX_COMPENSATION_S (so no plan or validity is stretched by an outage)."""
        delay = min(self._age_est_s or 0.0, MAX_COMPENSATION_S)
        return t + max(dt, math.ceil(delay / dt - 1e-9) * dt)

    def _plan(self, t: float, tick: Tick) -> list[tuple[str, Message]]:
        reports = list(self._robots.values())
        if self.dispatcher is not None:  # the robots at work plan first; idle ones plan round them
            reports.sort(key=lambda r: 0 if r.cargo else 1 if r.task_state in ("driving", "docking") else 2)
        robots = [
            RobotView(id=r.robot_id, t_s=r.t_sim, x=r.x, y=r.y, theta=r.theta, v=r.v, omega=r.omega,
                      goal=r.goal, max_speed_mps=r.max_speed, max_turn_rate_radps=r.max_turn_rate,
                      max_accel_mps2=r.max_accel, radius_m=r.radius)
            for r in reports
        ]
        if self.planner is None:
            self._monitor(t, robots, self._movers(None))
            return []
        t_eff = self.effect_time(t, tick.dt_s)
        # a time-stamped plan from the next tick (plan_from: next_tick): the robot reads it at its own
        # time when it arrives
        t_plan = t + tick.dt_s if self.planner.plans_from_next_tick else t_eff
        movers = self._movers(t_plan)
        decisions = self.planner.decide(robots, movers, t_plan, tick.dt_s, valid_from_s=t_eff,
                                        learned=self.patrols.routes(), standing=self.patrols.standing())
        out: list[tuple[str, Message]] = []
        for d in decisions:
            for oid, c in d.c_now.items():
                m = self.min_index.setdefault(oid, MinIndex())
                if c < m.c_s:
                    m.c_s, m.t_s, m.robot_id = float(c), t, d.robot_id
            rep = self._robots[d.robot_id]
            subgoal = d.subgoal if self.routes is None or d.subgoal is None else free_reach(
                self.routes.layout, (rep.x, rep.y), d.subgoal, rep.radius + SUBGOAL_CLEARANCE_M)
            # stepping aside for another robot: no advice about robots meanwhile (vehicles still count)
            yielding = self._yielding.get(d.robot_id, -math.inf) > t and d.target_id in self._robots
            fire = d.triggered and subgoal is not None and rep.mode != "done" and not yielding
            if fire:
                self._record_episode(t, d.robot_id, d.target_id, d.c_now.get(d.target_id) if d.target_id else None)
            elif self._triggered.get(d.robot_id, False):
                log.debug("t=%.1f s: %s released to its own target", t, d.robot_id)
            self._triggered[d.robot_id] = fire
            if not fire:
                continue
            assert subgoal is not None and d.valid_until_s is not None
            self.interventions[d.robot_id] = self.interventions.get(d.robot_id, 0) + 1
            if d.target_id:
                self.caused_by[d.target_id] = self.caused_by.get(d.target_id, 0) + 1
            sg = Subgoal(
                sender=self.sender, seq=self._next_seq(), t_sim=t, t_wall=self._wall(), robot_id=d.robot_id,
                tick=tick.tick, x=subgoal[0], y=subgoal[1], advised_speed=max(0.0, d.advised_speed_mps or 0.0),
                valid_until=d.valid_until_s, target_id=d.target_id,
                c_min=d.c_now.get(d.target_id, math.inf) if d.target_id else math.inf,
                indices={k: (v if not math.isnan(v) else math.inf) for k, v in d.c_now.items()},
                **_plan_fields(d),
            )
            out.append((keys.robot_key(self.config.cell, d.robot_id, "subgoal"), sg))
        return out

    def _movers(self, t_eff: float | None) -> list[MoverView]:
        """Every vehicle as tracked; one whose route is known moved along it to ``t_eff`` (the
        planner then extrapolates the others at constant velocity)."""
        out = []
        for o in self._tracks.values():
            if o.obstacle_id in self._robots:  # a track from before that id reported as a robot
                continue
            spec = self.known_routes.get(o.obstacle_id)
            if spec is None or t_eff is None:
                out.append(MoverView(id=o.obstacle_id, t_s=o.t_sim, x=o.x, y=o.y, vx=o.vx, vy=o.vy, radius_m=o.radius))
                continue
            x, y, vx, vy = (float(v) for v in predict_along_route(spec, (o.x, o.y), (o.vx, o.vy), t_eff - o.t_sim))
            out.append(MoverView(id=o.obstacle_id, t_s=t_eff, x=x, y=y, vx=vx, vy=vy, radius_m=o.radius))
        return out

    def _record_episode(self, t: float, robot_id: str, target: str | None, c: float | None) -> None:
        """Count one subgoal in its intervention episode; log when it opens a new one."""
        ep = self.episodes.add(t, robot_id, target, c)
        if ep.subgoals == 1:
            log.info("t=%.1f s: guiding %s around %s (C=%.2f s)", t, robot_id, target,
                     c if c is not None else math.inf)

    def _monitor(self, t: float, robots: list[RobotView], movers: list[MoverView]) -> None:
        """Collision indices only (no coordination): C for every robot against every mover/robot."""
        for r in robots:
            others = [(m.id, m.x, m.y, m.vx, m.vy) for m in movers] + [
                (o.id, o.x, o.y, o.v * math.cos(o.theta), o.v * math.sin(o.theta)) for o in robots if o.id != r.id]
            if not others:
                continue
            pos = np.array([o[1:3] for o in others])
            vel = np.array([o[3:5] for o in others])
            va = np.array([r.v * math.cos(r.theta), r.v * math.sin(r.theta)])
            c = collision_index(pos - np.array([r.x, r.y]), va[None, :], vel)
            for (oid, *_), c_j in zip(others, c.tolist(), strict=True):
                m = self.min_index.setdefault(oid, MinIndex())
                if c_j < m.c_s:
                    m.c_s, m.t_s, m.robot_id = float(c_j), t, r.id
            j = int(np.argmin(c))
            log.debug("t=%.1f s: %s smallest C=%.2f s (%s)", t, r.id, c[j], others[j][0])

    def stats(self) -> dict[str, Any]:
        total = LinkStats()
        for link in self._uplinks.values():
            total = total.merge(link.stats)
        return {
            "ticks": self.ticks,
            "ticks_left_out": self.left_out,
            "last_tick": self._tick.tick if self._tick is not None else None,
            "world_gone": self.world_gone,  # it ended because the world went away (not on the final tick)
            "tick_reanchors": self._ticks.reanchors,  # times it took the world's stream over a stray first tick
            "refused": self.refused,
            "coordination": self.planner is not None,
            "uplink": total.as_dict(),
            "uplink_per_robot": {rid: link.stats.as_dict() for rid, link in self._uplinks.items()},
            "data_age_s": {"mean": self.age_sum_s / self.age_count if self.age_count else None,
                           "max": self.age_max_s if self.age_count else None},
            "min_collision_index": {oid: {"c_s": _finite(m.c_s), "t_s": m.t_s, "robot_id": m.robot_id}
                                    for oid, m in sorted(self.min_index.items())},
            "subgoals_sent": dict(self.interventions),
            "subgoals_by_obstacle": dict(self.caused_by),
            "intervention_episodes": [ep.as_dict() for ep in self.episodes.episodes],
            "routes": None if self.routes is None else [p.as_dict() for p in self.routes.plans],
            "route_stalls": None if self.routes is None else dict(self.routes.stalls),
            "detours_sent": None if self.routes is None else dict(self.detours),
            "escapes": getattr(self.planner, "escapes", None),
            "dispatch": None if self.dispatcher is None else {**self.dispatcher.as_dict(),
                                                              **(self.deadlocks.as_dict() if self.deadlocks else {})},
        }


def _finite(value: float | None) -> float | None:
    return None if value is None or not math.isfinite(value) else float(value)


def link_seed(seed: int) -> int:
    return derive_seed(seed, "link")


def _plan_fields(d: Decision) -> dict:
    """The Subgoal fields of a decision's plan (none without one), at most MAX_PLAN_POINTS points."""
    if d.plan is None:
        return {}
    n = min(len(d.plan.xy), MAX_PLAN_POINTS)
    return {"plan_t0": max(0.0, d.plan.t0_s), "plan_dt": d.plan.dt_s, "plan_xy": d.plan.xy[:n],
            "plan_v": tuple(max(0.0, v) for v in d.plan.v[:n])}
