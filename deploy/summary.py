"""The run summary: one typed record, built once from what each process reports, for both drivers.

Each process reports on exit (world_sim: world.json with the outcome and per-robot metrics;
robot_agent: agent-<id>.json with downlink and subgoal counters; workcell_server: workcell.json
with the uplink, collision indices and interventions). :func:`build_summary` merges those
reports into a :class:`RunSummary`, whether they come from files (the processes) or from memory
(the in-process runner); summary.json is that record, and sweeps read it back with
:meth:`RunSummary.read`.

    summary = build_summary(spec, scenario, ProcessReports.read(out, scenario), processes, 12.3, None)
    summary.write(out / "summary.json"); RunSummary.read(out / "summary.json").outcome
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from pydantic import BaseModel, ConfigDict

from cell.scenario import Scenario
from protocol.link import LinkStats

Outcome = str  # reached | collision | timeout | running | failed


class _Record(BaseModel):
    # Infinity as in json.dumps: a clearance in an empty world is inf and must read back.
    model_config = ConfigDict(frozen=True, extra="forbid", ser_json_inf_nan="constants")


class Collision(_Record):
    t: float  # [s]
    other_id: str | None
    x: float  # [m]
    y: float  # [m]
    robot_id: str | None = None


class RobotResult(_Record):
    """One robot's outcome and metrics (from the world)."""

    outcome: Outcome
    time_to_goal_s: float | None
    path_length_m: float
    min_clearance_m: float
    collisions: list[Collision]
    interventions: int  # ticks steered by a workcell subgoal
    subgoal_episodes: int
    lower_bound_s: float | None  # shortest collision-free route / top speed (None: no route)
    straight_lower_bound_s: float | None = None  # straight line / top speed


class LinkTotals(_Record):
    sent: int = 0
    dropped: int = 0
    delivered: int = 0
    mean_delay_s: float | None = None
    max_delay_s: float | None = None


class LinkSummary(_Record):
    latency_ms: float | None = None
    jitter_ms: float | None = None
    loss: float | None = None
    uplink: LinkTotals | None = None
    downlink: LinkTotals | None = None


class SubgoalCounters(_Record):
    subgoals_received: int | None = None
    subgoals_applied: int | None = None
    subgoals_applied_ticks: int | None = None
    subgoals_stale: int | None = None
    subgoals_invalid: int | None = None
    subgoals_unknown_sender: int | None = None


class ProcessExit(_Record):
    name: str
    pid: int | None
    exit_code: int | None


class MinIndex(_Record):
    c_s: float | None  # [s] None = never closing
    t_s: float | None
    robot_id: str | None


class DataAge(_Record):
    mean: float | None
    max: float | None


class EpisodeRecord(_Record):
    t_s: float
    t_end_s: float
    robot_id: str
    obstacle_id: str | None
    c_s: float | None = None
    obstacles: dict[str, int]
    subgoals: int


class RouteRecord(_Record):
    robot_id: str
    version: int
    t_s: float  # [s]
    reason: str  # plan | replan | stall
    waypoints: list[tuple[float, float]]  # [m]


class Degraded(_Record):
    t_start_s: float  # [s] sim time the workcell was left out
    t_end_s: float | None  # [s] when it rejoined (None: it did not)
    why: str


class JobRecord(_Record):
    """One transport job as the world saw it (times [s] are sim times; None: not yet)."""

    id: str
    from_station: str
    to_station: str
    release_s: float
    deadline_s: float
    load_s: float
    unload_s: float
    robot_id: str | None
    t_start_s: float | None  # the robot's first tick on it
    t_load_start_s: float | None
    t_loaded_s: float | None
    t_unload_start_s: float | None
    t_delivered_s: float | None
    lateness_s: float | None  # delivered - deadline (negative: early)
    late: bool


class FleetRobotRecord(_Record):
    jobs: list[str]
    delivered: int
    utilisation: float  # share of its running ticks spent on a job
    distance_m: float
    dock_refused: int


class Production(_Record):
    """summary.json's production metrics (runs with transport jobs), from the world."""

    released: int
    completed: int
    late: int
    total: int
    throughput_per_h: float | None  # jobs delivered per hour up to the last delivery (the run's end if not all)
    throughput_bound_per_h: float | None = None  # each robot back to back with the floor to itself
    throughput_ratio: float | None = None  # throughput / bound
    lateness_mean_s: float | None
    lateness_max_s: float | None
    tardiness_mean_s: float | None  # mean of max(0, lateness)
    makespan_s: float | None  # sim time of the last delivery
    robots: dict[str, FleetRobotRecord]
    jobs: list[JobRecord]


class Recording(_Record):
    path: str
    messages: int
    bad_messages: int


class RunSummary(_Record):
    """summary.json. Fields after ``robots`` are the workcell's (None without one) and the harness's."""

    scenario: str
    scenario_source: str | None = None
    seed: int | None = None
    mode: str | None = None
    planner: str | None = None
    collision_monitor: bool | None = None  # the agents' onboard sonar collision monitor was on
    workcell: bool | None = None
    outcome: Outcome
    failure: str | None = None
    sim_time_s: float | None = None
    time_to_goal_s: float | None = None
    lower_bound_s: float | None = None  # [s] shortest collision-free route / top speed
    straight_lower_bound_s: float | None = None  # [s] straight line / top speed
    path_length_m: float | None = None
    min_clearance_m: float | None = None
    collisions: list[Collision] = []
    interventions: int = 0  # distinct subgoals applied, over all robots
    intervention_ticks: int = 0
    ticks: int | None = None
    late_commands: int | None = None
    late_ticks: int | None = None  # real time: ticks stepped more than a period late
    command_timeouts: int | None = None  # real time: robots stopped because their commands stopped
    workcell_degraded: list[Degraded] | None = None  # when the workcell was gone or silent
    wall_time_s: float | None = None
    sim_wall_time_s: float | None = None
    link: LinkSummary = LinkSummary()
    subgoals: dict[str, SubgoalCounters] = {}
    bad_messages: int = 0
    refused: int = 0  # decoded but impossible: advice or TickDone from the future, tick jumps, bad scans
    link_silences: int = 0  # times an agent stopped hearing the workcell (no heartbeat for 3 s)
    monitor_slow_ticks: int = 0  # ticks an agent's collision monitor lowered its planner's speed, over all robots
    monitor_stop_ticks: int = 0  # ticks it stopped the robot, over all robots
    processes: list[ProcessExit] = []
    robots: dict[str, RobotResult] = {}
    time_ratio: float | None = None  # time to goal / lower bound
    min_collision_index: dict[str, MinIndex] | None = None
    data_age_s: DataAge | None = None
    intervention_episodes: list[EpisodeRecord] | None = None
    subgoals_sent: dict[str, int] | None = None
    subgoals_by_obstacle: dict[str, int] | None = None
    routes: list[RouteRecord] | None = None  # every route version the workcell planned
    route_stalls: dict[str, int] | None = None  # robot id -> stalls the workcell guided out of
    detours_sent: dict[str, int] | None = None
    escapes: dict[str, int] | None = None  # space-time decisions that took the escape search's way, per robot
    production: Production | None = None  # transport jobs: the world's account
    dispatch: dict[str, Any] | None = None  # transport jobs: the workcell's assignments
    workcell_strategy: str | None = None
    ready_s: float | None = None  # [s] wall time until every process was up
    recording: Recording | None = None

    def write(self, path: Path) -> None:
        path.write_text(self.model_dump_json(indent=2) + "\n")

    @classmethod
    def read(cls, path: Path) -> RunSummary:
        """Raises OSError or pydantic.ValidationError (a ValueError)."""
        return cls.model_validate_json(path.read_text())


@dataclass(frozen=True)
class ProcessReports:
    """What each process reported (JSON objects), None where a process wrote nothing."""

    world: dict[str, Any] | None
    agents: dict[str, dict[str, Any] | None]  # robot id -> report
    workcell: dict[str, Any] | None

    @classmethod
    def read(cls, out: Path, scenario: Scenario) -> ProcessReports:
        """From world.json, agent-<id>.json and workcell.json in ``out``."""
        return cls(_load(out / "world.json"), {r.id: _load(out / f"agent-{r.id}.json") for r in scenario.robots},
                   _load(out / "workcell.json"))


def _load(path: Path) -> dict[str, Any] | None:
    try:
        return json.loads(path.read_text())
    except (OSError, json.JSONDecodeError):
        return None


def _link_total(parts: list[dict[str, Any]]) -> LinkTotals:
    total = LinkStats()
    for p in parts:
        n = p.get("delivered", 0)
        mean = p.get("mean_delay_s") or 0.0
        total = total.merge(LinkStats(p.get("sent", 0), p.get("dropped", 0), n, mean * n, p.get("max_delay_s") or 0.0))
    d = total.as_dict()
    return LinkTotals(**{k: d[k] for k in ("sent", "dropped", "delivered", "mean_delay_s", "max_delay_s")})


def _workcell_fields(workcell: dict[str, Any] | None) -> dict[str, Any]:
    if workcell is None:
        return {}
    keys = ("min_collision_index", "data_age_s", "intervention_episodes", "subgoals_sent", "subgoals_by_obstacle",
            "routes", "route_stalls", "detours_sent", "escapes", "dispatch")
    return {k: workcell.get(k) for k in keys}


def _robot_totals(robots: dict[str, RobotResult]) -> dict[str, Any]:
    per = list(robots.values())
    reached = [r.time_to_goal_s for r in per]
    t_goal = max(reached) if per and all(t is not None for t in reached) else None  # type: ignore[type-var]
    bounds = [r.lower_bound_s for r in per]
    bound = max(bounds) if per and None not in bounds else None  # type: ignore[type-var]
    straight = [r.straight_lower_bound_s for r in per]
    return {
        "time_to_goal_s": t_goal,
        "lower_bound_s": bound,
        "straight_lower_bound_s": max(straight) if per and None not in straight else None,  # type: ignore[type-var]
        "path_length_m": sum(r.path_length_m for r in per) if per else None,
        "min_clearance_m": min(r.min_clearance_m for r in per) if per else None,
        "collisions": [c.model_copy(update={"robot_id": rid}) for rid, r in robots.items() for c in r.collisions],
        "intervention_ticks": sum(r.interventions for r in per),
        "time_ratio": t_goal / bound if t_goal is not None and bound else None,
    }


_SUBGOAL_KEYS = tuple(SubgoalCounters.model_fields)


def build_summary(options: dict[str, Any], scenario: Scenario, reports: ProcessReports,
                  processes: list[dict[str, Any]], wall_time_s: float, failure: str | None,
                  **harness: Any) -> RunSummary:
    """Merge the process reports of one run (``options``: RunSpec.options; ``harness``: the
    harness's own fields, e.g. ``workcell_strategy``, ``ready_s``, ``recording``)."""
    world = reports.world or {}
    ws = world.get("world", {})
    robots = {rid: RobotResult.model_validate(r) for rid, r in ws.get("robots", {}).items()}
    agents = {rid: a for rid, a in reports.agents.items() if a}
    wc = reports.workcell
    link = LinkSummary(latency_ms=options.get("latency_ms"), jitter_ms=options.get("jitter_ms"),
                       loss=options.get("loss"), uplink=_link_total([wc.get("uplink", {})]) if wc else None,
                       downlink=_link_total([a.get("downlink", {}) for a in agents.values()]))
    return RunSummary(
        scenario=scenario.name, scenario_source=scenario.source, seed=world.get("seed", options.get("seed")),
        mode=options.get("mode"), planner=options.get("planner"), collision_monitor=options.get("collision_monitor"),
        workcell=options.get("workcell"),
        outcome=ws.get("outcome", "failed") if failure is None else "failed", failure=failure,
        sim_time_s=ws.get("sim_time_s"), **_robot_totals(robots), production=ws.get("production"),
        interventions=sum(int(a.get("subgoals_applied", 0)) for a in agents.values()),
        ticks=world.get("ticks", ws.get("ticks")), late_commands=world.get("late_commands"),
        late_ticks=world.get("late_ticks"),
        command_timeouts=world.get("command_timeouts"), workcell_degraded=world.get("workcell_degraded"),
        wall_time_s=round(wall_time_s, 3), sim_wall_time_s=world.get("wall_time_s"), link=link,
        subgoals={rid: SubgoalCounters(**{k: a.get(k) for k in _SUBGOAL_KEYS}) for rid, a in agents.items()},
        bad_messages=sum(int(x.get("bad_messages", 0)) for x in [world, wc or {}, *agents.values()]),
        refused=int(world.get("refused", 0)) + sum(int(a.get("refused", 0)) + int(a.get("scans_refused", 0))
                                                   for a in agents.values()),
        link_silences=sum(int(a.get("link_silences", 0)) for a in agents.values()),
        monitor_slow_ticks=sum(int(a.get("monitor_slow_ticks", 0)) for a in agents.values()),
        monitor_stop_ticks=sum(int(a.get("monitor_stop_ticks", 0)) for a in agents.values()),
        processes=[ProcessExit(**p) for p in processes], robots=robots, **_workcell_fields(wc), **harness)


def format_summary(s: RunSummary) -> str:
    """A few lines for a person."""
    def num(v: Any, unit: str = "", fmt: str = ".2f") -> str:
        return "-" if v is None or (isinstance(v, float) and not math.isfinite(v)) else f"{v:{fmt}}{unit}"

    lines = [
        f"{s.scenario}: {s.outcome.upper()}  (planner {s.planner}, "
        f"{'with' if s.workcell else 'no'} workcell, {s.mode}, seed {s.seed})",
        f"  time to goal {num(s.time_to_goal_s, ' s', '.1f')} (lower bound {num(s.lower_bound_s, ' s', '.1f')}, "
        f"ratio {num(s.time_ratio, '', '.3f')}), sim time {num(s.sim_time_s, ' s', '.1f')}, "
        f"{s.ticks} ticks in {num(s.wall_time_s, ' s', '.1f')} wall",
        f"  path {num(s.path_length_m, ' m')}, min clearance {num(s.min_clearance_m, ' m', '.3f')}, "
        f"collisions {len(s.collisions)}, interventions {s.interventions} subgoals applied "
        f"({s.intervention_ticks} ticks)",
    ]
    p = s.production
    if p is not None:
        lines.append(f"  jobs: {p.completed}/{p.total} delivered, {p.late} late, throughput "
                     f"{num(p.throughput_per_h, ' jobs/h', '.1f')} ({num(p.throughput_ratio, '', '.2f')} of "
                     f"{num(p.throughput_bound_per_h, '', '.0f')} with the floor to itself), lateness mean {num(p.lateness_mean_s, ' s', '.1f')} "
                     f"max {num(p.lateness_max_s, ' s', '.1f')}, makespan {num(p.makespan_s, ' s', '.1f')}")
        lines.append("  robots: " + ", ".join(f"{rid} {r.delivered} jobs, busy {100 * r.utilisation:.0f} %, "
                                             f"{r.distance_m:.0f} m" for rid, r in p.robots.items()))
        d = s.dispatch or {}
        if d.get("deadlocks") or d.get("blockers") or d.get("returned"):
            lines.append(f"  fleet: {d.get('deadlocks', 0)} deadlocks broken (one robot yielded), "
                         f"{d.get('blockers', 0)} waiting robots moved out of the way, "
                         f"{d.get('returned', 0)} jobs given back by a robot that stopped")
    if s.monitor_slow_ticks or s.monitor_stop_ticks:
        lines.append(f"  collision monitor: slowed the robot on {s.monitor_slow_ticks} ticks, "
                     f"stopped it on {s.monitor_stop_ticks}")
    for c in s.collisions:
        lines.append(f"  collision: {c.robot_id} with {c.other_id} at t={c.t:.1f} s ({c.x:.2f}, {c.y:.2f})")
    for ep in s.intervention_episodes or []:
        causes = ", ".join(f"{k} ({v})" for k, v in ep.obstacles.items())
        lines.append(f"  intervention: t={ep.t_s:.1f}-{ep.t_end_s:.1f} s {ep.robot_id}: "
                     f"{ep.subgoals} subgoals, caused by {causes or ep.obstacle_id}")
    for name, st in (("uplink", s.link.uplink), ("downlink", s.link.downlink)):
        if st is not None and st.sent:
            lines.append(f"  {name}: sent {st.sent}, dropped {st.dropped}, delivered {st.delivered}, "
                         f"mean delay {num((st.mean_delay_s or 0) * 1e3, ' ms', '.0f')}")
    if s.failure:
        lines.append(f"  FAILURE: {s.failure}")
    return "\n".join(lines)
