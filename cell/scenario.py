"""Scenario files: YAML (metres, degrees, seconds) validated once into frozen SI models.

The file schema (versions 1 and 2) is the pydantic ``_*File`` models below, with unknown fields
forbidden; :func:`scenario_from_dict` converts a validated file into :class:`Scenario`
(radians, SI names). Any problem raises :class:`ScenarioError` with a one-line message
``<file>: <field path>: <what is wrong>``.

Example:
    scenario = load_scenario("table1")
    segments = scenario.wall_segments()  # (K, 4) [x1, y1, x2, y2] [m]
"""

from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass, field, replace
from importlib import resources
from pathlib import Path
from typing import Annotated, Any, Literal

import numpy as np
import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError
from shapely.geometry import Point as ShapelyPoint
from shapely.geometry import Polygon

from protocol.errors import first_error

__all__ = [
    "JobSpec",
    "MachineSpec",
    "ObstacleSpec",
    "RobotSpec",
    "Scenario",
    "ScenarioError",
    "SonarSpec",
    "StationSpec",
    "list_scenarios",
    "load_scenario",
    "scenario_bounds",
    "scenario_from_dict",
    "scenario_to_yaml_dict",
    "with_fleet",
]

SCHEMA_VERSION = 2  # newest file version; version 1 files load unchanged
SCHEMA_VERSIONS = (1, 2)
_YAML_LOADER = getattr(yaml, "CSafeLoader", yaml.SafeLoader)  # libyaml, where PyYAML was built with it: ~5x faster


def safe_yaml(text: str) -> Any:
    """``yaml.safe_load`` with libyaml's safe loader where PyYAML has it (the same data, ~5x faster)."""
    return yaml.load(text, Loader=_YAML_LOADER)  # noqa: S506 - a safe loader


Repeat = Literal["once", "loop", "patrol"]
StationKind = Literal["setup", "machine", "depot", "charger"]
VehicleKind = Literal["agv", "forklift", "cart", "person", "other"]
Point = tuple[float, float]


class ScenarioError(ValueError):
    """A scenario that cannot be used; ``str`` is one line: ``<file>: <field path>: <problem>``."""


# --------------------------------------------------------------------------- SI models


@dataclass(frozen=True)
class SonarSpec:
    """Sonar ring parameters (SI)."""

    count: int = 16  # sensors evenly spaced CCW, sensor 0 forward
    beam_width_rad: float = math.radians(25.0)  # [rad] full cone
    min_range_m: float = 0.15  # [m]
    max_range_m: float = 5.0  # [m]
    noise_std_m: float = 0.01  # [m]
    dropout: float = 0.0  # probability that a reading returns max_range


@dataclass(frozen=True)
class RobotSpec:
    """One robot (SI)."""

    id: str
    start: Point  # [m]
    heading_rad: float  # [rad] CCW from +x
    goal: Point  # [m] (a station's position when the file names one)
    max_speed_mps: float  # [m/s]
    max_turn_rate_radps: float  # [rad/s]
    max_accel_mps2: float | None  # [m/s^2], None = unlimited
    radius_m: float  # [m]
    goal_station: str | None = None  # the station the file names as goal, if any
    # With jobs, ``goal`` is where the robot parks when it has none (its start unless the file gives one).


@dataclass(frozen=True)
class ObstacleSpec:
    """One moving obstacle (SI): constant velocity (start + heading) or a waypoint path."""

    id: str
    radius_m: float  # [m]
    speed_mps: float  # [m/s]
    start: Point | None = None  # [m]
    heading_rad: float | None = None  # [rad]
    waypoints: tuple[Point, ...] | None = None  # [m]
    repeat: Repeat = "once"
    kind: VehicleKind = "other"
    route_known: bool = False  # the workcell knows its route (waypoints, repeat, speed; or heading, speed)


@dataclass(frozen=True)
class StationSpec:
    """A place a robot docks at: the set-up station, a machine's load port, a depot, a charger."""

    id: str
    kind: StationKind
    x: float  # [m]
    y: float  # [m]
    heading_rad: float  # [rad] docking heading

    @property
    def position(self) -> Point:
        return (self.x, self.y)


@dataclass(frozen=True)
class JobSpec:
    """One transport job: carry a load from station ``from_station`` to ``to_station``."""

    id: str
    from_station: str
    to_station: str
    release_s: float  # [s] sim time from which it may be started
    deadline_s: float  # [s] sim time by which it should be delivered
    load_s: float  # [s] docked at from_station to load
    unload_s: float  # [s] docked at to_station to unload


@dataclass(frozen=True)
class MachineSpec:
    """A machine block: a closed polygon [m] that is a wall to the robots and their sonar."""

    id: str
    polygon: tuple[Point, ...]  # vertices, not repeated at the end


@dataclass(frozen=True)
class Scenario:
    """A validated scenario in SI units; ``source`` (file or ``<dict>``) is not compared."""

    version: int
    name: str
    description: str
    dt_s: float  # [s] control period, one world tick
    duration_s: float  # [s] sim time limit
    seed: int
    goal_tolerance_m: float  # [m]
    sonar: SonarSpec
    robots: tuple[RobotSpec, ...]
    obstacles: tuple[ObstacleSpec, ...]
    walls: tuple[tuple[Point, ...], ...]  # polylines [m]
    stations: tuple[StationSpec, ...] = ()
    machines: tuple[MachineSpec, ...] = ()
    jobs: tuple[JobSpec, ...] = ()  # transport jobs (a schedule expanded), release order
    source: str = field(default="<dict>", compare=False)

    @property
    def has_jobs(self) -> bool:
        """A production run: the robots carry the jobs (and park at their goals when idle)."""
        return bool(self.jobs)

    def wall_polylines(self) -> list[tuple[Point, ...]]:
        """Every wall polyline, machine outlines closed, walls first [m]."""
        return [*self.walls, *((*m.polygon, m.polygon[0]) for m in self.machines)]

    def wall_segments(self) -> np.ndarray:
        """All wall polylines (machines included) as ``(K, 4)`` segments ``[x1, y1, x2, y2]`` [m]."""
        lines = [w for w in self.wall_polylines() if len(w) >= 2]
        if not lines:
            return np.zeros((0, 4))
        pts = np.array([p for w in lines for p in w], dtype=np.float64)  # every point, line after line
        starts = np.ones(len(pts) - 1, dtype=bool)
        starts[np.cumsum([len(w) for w in lines])[:-1] - 1] = False  # a line's last point starts no segment
        return np.hstack((pts[:-1][starts], pts[1:][starts]))

    def station(self, station_id: str) -> StationSpec:
        """The station ``station_id``; KeyError if there is none."""
        for s in self.stations:
            if s.id == station_id:
                return s
        raise KeyError(station_id)


def scenario_bounds(scenario: Scenario) -> tuple[float, float, float, float]:
    """Bounding box [m] of everything in the scenario: walls, robot starts and goals, obstacles."""
    pts: list[tuple[float, float]] = []
    for wall in scenario.wall_polylines():
        pts.extend(wall)
    for r in scenario.robots:
        pts += [tuple(r.start), tuple(r.goal)]
    for o in scenario.obstacles:
        if o.start is not None:
            pts.append(tuple(o.start))
        if o.waypoints is not None:
            pts.extend(o.waypoints)
    xs, ys = [p[0] for p in pts], [p[1] for p in pts]
    return (min(xs), min(ys), max(xs), max(ys))


# --------------------------------------------------------------------------- file schema


Ident = Annotated[str, Field(pattern=r"^[A-Za-z0-9_.-]{1,64}$")]  # goes into bus keys: no '/', '*', '$'
MAX_DT_S = 1.0  # [s] a longer control period is not a control loop
MAX_DURATION_S = 86_400.0  # [s] one day of sim time
MAX_TICKS = 10_000_000  # duration / dt
MAX_JOBS = 10_000  # transport jobs in one scenario


class _Base(BaseModel):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False, frozen=True)


class _SonarFile(_Base):
    count: int = Field(16, ge=1)
    beam_width: float = Field(25.0, gt=0, le=360)  # [deg] full cone
    min_range: float = Field(0.15, ge=0)  # [m]
    max_range: float = Field(5.0, gt=0)  # [m]
    noise_std: float = Field(0.01, ge=0)  # [m]
    dropout: float = Field(0.0, ge=0, le=1)


class _RobotFile(_Base):
    id: Ident
    start: Point  # [m]
    heading: float  # [deg]
    goal: Point | str | None = None  # [m], or a station id (version 2); optional with jobs (where it parks)
    max_speed: float = Field(gt=0)  # [m/s]
    max_turn_rate: float = Field(gt=0)  # [deg/s]
    max_accel: float | None = Field(None, gt=0)  # [m/s^2]
    radius: float = Field(gt=0)  # [m]


class _ObstacleFile(_Base):
    id: Ident
    start: Point | None = None  # [m]
    heading: float | None = None  # [deg]
    waypoints: list[Point] | None = Field(None, min_length=2)  # [m]
    repeat: Repeat | None = None
    speed: float = Field(gt=0)  # [m/s]
    radius: float = Field(gt=0)  # [m]
    kind: VehicleKind | None = None  # version 2; default other
    route_known: bool | None = None  # version 2; default: waypoint vehicles yes, people and CV no


class _StationFile(_Base):
    id: Ident
    kind: StationKind
    pose: tuple[float, float, float]  # [m, m, deg]


class _MachineFile(_Base):
    id: Ident
    polygon: list[Point] = Field(min_length=3)  # [m], closed automatically


class _JobFile(_Base):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False, frozen=True, populate_by_name=True)

    id: Ident
    from_: Ident = Field(alias="from")  # station id
    to: Ident  # station id
    release: float = Field(0.0, ge=0)  # [s]
    deadline: float = Field(gt=0)  # [s]
    load_s: float = Field(0.0, ge=0, le=3600)  # [s]
    unload_s: float = Field(0.0, ge=0, le=3600)  # [s]


class _ScheduleFile(_Base):
    """Jobs drawn deterministically: Poisson releases at ``rate_per_h`` from ``start``, ``from``
    taken in turn from its list, ``to`` uniformly from its list, all from ``seed``."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False, frozen=True, populate_by_name=True)

    rate_per_h: float = Field(gt=0, le=36_000)  # [jobs/h]
    seed: int = Field(0, ge=0, lt=2**63)
    from_: Ident | list[Ident] = Field(alias="from")  # station id(s), taken in turn
    to: list[Ident] = Field(min_length=1)  # station ids, drawn uniformly
    deadline_s: float = Field(gt=0)  # [s] after release
    count: int = Field(ge=1, le=MAX_JOBS)
    start: float = Field(0.0, ge=0)  # [s] the releases start after this
    load_s: float = Field(0.0, ge=0, le=3600)  # [s]
    unload_s: float = Field(0.0, ge=0, le=3600)  # [s]
    prefix: Ident = "job"  # job ids are <prefix>01, <prefix>02, ...


class _ScenarioFile(_Base):
    version: int
    name: str = Field(min_length=1)
    description: str = ""
    dt: float = Field(gt=0, le=MAX_DT_S)  # [s]
    duration: float = Field(gt=0, le=MAX_DURATION_S)  # [s]
    seed: int = Field(0, ge=0, lt=2**63)
    goal_tolerance: float = Field(gt=0)  # [m]
    sonar: _SonarFile = _SonarFile()
    robots: list[_RobotFile] = Field(min_length=1)
    obstacles: list[_ObstacleFile] | None = None
    walls: list[Annotated[list[Point], Field(min_length=2)]] | None = None
    stations: list[_StationFile] | None = None  # version 2
    machines: list[_MachineFile] | None = None  # version 2
    jobs: list[_JobFile] | None = Field(None, max_length=MAX_JOBS)  # version 2
    schedule: _ScheduleFile | None = None  # version 2: jobs generated instead of listed


# --------------------------------------------------------------------------- errors


def _fail(source: str, path: str, what: str) -> ScenarioError:
    return ScenarioError(f"{source}: {path}: {what}")


# --------------------------------------------------------------------------- conversion


def _deg_to_rad(deg: float) -> float:
    return math.radians(deg)


def _rad_to_deg(rad: float) -> float:
    """Degrees that convert back to exactly ``rad`` (keeps load(dump(s)) == s)."""
    d = math.degrees(rad)
    for cand in (round(d, 9), d):
        if math.radians(cand) == rad:
            return cand
    lo = hi = d
    for _ in range(8):
        lo, hi = math.nextafter(lo, -math.inf), math.nextafter(hi, math.inf)
        for cand in (lo, hi):
            if math.radians(cand) == rad:
                return cand
    return d


def _pt(p: Point) -> Point:
    return (float(p[0]), float(p[1]))


def _check(f: _ScenarioFile, source: str) -> None:
    """Cross-field rules pydantic field constraints cannot express."""
    if f.version not in SCHEMA_VERSIONS:
        raise _fail(source, "version", f"must be one of {', '.join(map(str, SCHEMA_VERSIONS))}, got {f.version}")
    if f.sonar.max_range <= f.sonar.min_range:
        raise _fail(source, "sonar.max_range", f"must be > min_range ({f.sonar.min_range})")
    if f.duration / f.dt > MAX_TICKS:
        raise _fail(source, "duration", f"duration / dt = {f.duration / f.dt:.3g} ticks; at most {MAX_TICKS:,}")
    if f.version < 2:
        _check_v1_only(f, source)
    _check_unique(source, [("robots", i, r.id) for i, r in enumerate(f.robots)]
                  + [("obstacles", i, o.id) for i, o in enumerate(f.obstacles or [])])
    _check_unique(source, [("stations", i, s.id) for i, s in enumerate(f.stations or [])])
    _check_unique(source, [("machines", i, m.id) for i, m in enumerate(f.machines or [])])
    stations = {s.id for s in f.stations or []}
    _check_jobs(f, source, stations)
    for i, r in enumerate(f.robots):
        if r.goal is None and not (f.jobs or f.schedule):
            raise _fail(source, f"robots[{i}].goal", "required (only a scenario with jobs may leave it out)")
        if isinstance(r.goal, str) and r.goal not in stations:
            known = ", ".join(sorted(stations)) or "none"
            raise _fail(source, f"robots[{i}].goal", f"no station {r.goal!r} (stations: {known})")
    for i, m in enumerate(f.machines or []):
        if not Polygon(m.polygon).is_valid or Polygon(m.polygon).area <= 0.0:
            raise _fail(source, f"machines[{i}].polygon", "must be a simple polygon with an area (no self-crossing)")
    for i, o in enumerate(f.obstacles or []):
        _check_obstacle(o, f"obstacles[{i}]", source)


def _check_jobs(f: _ScenarioFile, source: str, stations: set[str]) -> None:
    """Jobs name known, distinct stations and end after they start; a list or a schedule, not both."""
    if f.jobs and f.schedule is not None:
        raise _fail(source, "schedule", "give either jobs or a schedule, not both")
    known = ", ".join(sorted(stations)) or "none"

    def station(where: str, sid: str) -> None:
        if sid not in stations:
            raise _fail(source, where, f"no station {sid!r} (stations: {known})")

    _check_unique(source, [("jobs", i, j.id) for i, j in enumerate(f.jobs or [])])
    for i, j in enumerate(f.jobs or []):
        station(f"jobs[{i}].from", j.from_)
        station(f"jobs[{i}].to", j.to)
        if j.from_ == j.to:
            raise _fail(source, f"jobs[{i}].to", f"must differ from 'from' ({j.from_!r})")
        if j.deadline <= j.release:
            raise _fail(source, f"jobs[{i}].deadline", f"must be after its release ({j.release:g} s)")
    if f.schedule is not None:
        sched = f.schedule
        froms = [sched.from_] if isinstance(sched.from_, str) else sched.from_
        if not froms:
            raise _fail(source, "schedule.from", "must name at least one station")
        for k, sid in enumerate(froms):
            station(f"schedule.from[{k}]" if isinstance(sched.from_, list) else "schedule.from", sid)
        for k, sid in enumerate(sched.to):
            station(f"schedule.to[{k}]", sid)
        for sid in froms:
            if not set(sched.to) - {sid}:
                raise _fail(source, "schedule.to", f"must name a station other than 'from' {sid!r}")


def _check_v1_only(f: _ScenarioFile, source: str) -> None:
    """Version 1 files have no stations, machines, jobs, station goals or vehicle kinds."""
    for name in ("stations", "machines", "jobs", "schedule"):
        if getattr(f, name) is not None:
            raise _fail(source, name, "needs version: 2")
    for i, r in enumerate(f.robots):
        if isinstance(r.goal, str):
            raise _fail(source, f"robots[{i}].goal", "a station goal needs version: 2")
    for i, o in enumerate(f.obstacles or []):
        for name in ("kind", "route_known"):
            if getattr(o, name) is not None:
                raise _fail(source, f"obstacles[{i}].{name}", "needs version: 2")


def _check_unique(source: str, items: list[tuple[str, int, str]]) -> None:
    seen: dict[str, str] = {}
    for group, i, ident in items:
        where = f"{group}[{i}].id"
        if ident in seen:
            raise _fail(source, where, f"duplicate id {ident!r} (also {seen[ident]})")
        seen[ident] = where


def _check_obstacle(o: _ObstacleFile, here: str, source: str) -> None:
    has_cv = o.start is not None or o.heading is not None
    if has_cv and o.waypoints is not None:
        raise _fail(source, here, "give either start + heading or waypoints, not both")
    if o.waypoints is None:
        if o.start is None:
            raise _fail(source, f"{here}.start", "required (or give waypoints)")
        if o.heading is None:
            raise _fail(source, f"{here}.heading", "required with start")
        if o.repeat is not None:
            raise _fail(source, f"{here}.repeat", "only allowed with waypoints")


def _robot_si(r: _RobotFile, stations: dict[str, StationSpec]) -> RobotSpec:
    station = stations[r.goal] if isinstance(r.goal, str) else None
    goal = r.start if r.goal is None else r.goal  # with jobs: parks where it starts
    return RobotSpec(
        id=r.id,
        start=_pt(r.start),
        heading_rad=_deg_to_rad(r.heading),
        goal=station.position if station is not None else _pt(goal),  # type: ignore[arg-type]
        max_speed_mps=r.max_speed,
        max_turn_rate_radps=_deg_to_rad(r.max_turn_rate),
        max_accel_mps2=r.max_accel,
        radius_m=r.radius,
        goal_station=station.id if station is not None else None,
    )


def _obstacle_si(o: _ObstacleFile) -> ObstacleSpec:
    kind = o.kind or "other"
    known = o.route_known if o.route_known is not None else (o.waypoints is not None and kind != "person")
    return ObstacleSpec(
        id=o.id,
        radius_m=o.radius,
        speed_mps=o.speed,
        start=None if o.start is None else _pt(o.start),
        heading_rad=None if o.heading is None else _deg_to_rad(o.heading),
        waypoints=None if o.waypoints is None else tuple(_pt(p) for p in o.waypoints),
        repeat=o.repeat or "once",
        kind=kind,
        route_known=known,
    )


def _jobs_si(f: _ScenarioFile) -> tuple[JobSpec, ...]:
    """The listed jobs, or the schedule's drawn, in release order (ties: file order)."""
    if f.schedule is None:
        jobs = [JobSpec(j.id, j.from_, j.to, j.release, j.deadline, j.load_s, j.unload_s) for j in f.jobs or []]
        return tuple(sorted(jobs, key=lambda j: j.release_s))
    return schedule_jobs(f.schedule)


def schedule_jobs(sched: _ScheduleFile) -> tuple[JobSpec, ...]:
    """The jobs a schedule stands for (see :class:`_ScheduleFile`); the same seed, the same jobs."""
    rng = np.random.default_rng(sched.seed)
    froms = [sched.from_] if isinstance(sched.from_, str) else list(sched.from_)
    width = max(2, len(str(sched.count)))
    t, out = sched.start, []
    for k in range(sched.count):
        t += float(rng.exponential(3600.0 / sched.rate_per_h))
        src = froms[k % len(froms)]
        choices = [s for s in sched.to if s != src]
        dst = choices[int(rng.integers(len(choices)))]
        release = round(t, 3)
        out.append(JobSpec(f"{sched.prefix}{k + 1:0{width}d}", src, dst, release, round(release + sched.deadline_s, 3),
                           sched.load_s, sched.unload_s))
    return tuple(out)


def _sonar_si(s: _SonarFile) -> SonarSpec:
    return SonarSpec(count=s.count, beam_width_rad=_deg_to_rad(s.beam_width), min_range_m=s.min_range,
                     max_range_m=s.max_range, noise_std_m=s.noise_std, dropout=s.dropout)


def scenario_from_dict(data: dict, source: str = "<dict>") -> Scenario:
    """Validate a scenario in file units and convert it to SI.

    Args:
        data: Parsed YAML mapping (metres, degrees, seconds).
        source: File name used in error messages.

    Returns:
        The frozen SI :class:`Scenario`.

    Raises:
        ScenarioError: One line naming ``source``, the field path and the problem.
    """
    if not isinstance(data, dict):
        raise _fail(source, "<root>", f"must be a mapping, got {type(data).__name__}")
    try:
        f = _ScenarioFile.model_validate(data)
    except ValidationError as exc:
        path, problem = first_error(exc)
        raise _fail(source, path or "<root>", problem) from None
    _check(f, source)
    stations = tuple(StationSpec(s.id, s.kind, float(s.pose[0]), float(s.pose[1]), _deg_to_rad(s.pose[2]))
                     for s in f.stations or [])
    by_id = {s.id: s for s in stations}
    scenario = Scenario(
        version=f.version,
        name=f.name,
        description=f.description,
        dt_s=f.dt,
        duration_s=f.duration,
        seed=f.seed,
        goal_tolerance_m=f.goal_tolerance,
        sonar=_sonar_si(f.sonar),
        robots=tuple(_robot_si(r, by_id) for r in f.robots),
        obstacles=tuple(_obstacle_si(o) for o in f.obstacles or []),
        walls=tuple(tuple(_pt(p) for p in w) for w in (f.walls or [])),
        stations=stations,
        machines=tuple(MachineSpec(m.id, tuple(_pt(p) for p in m.polygon)) for m in f.machines or []),
        jobs=_jobs_si(f),
        source=source,
    )
    _check_starts(scenario, source)
    return scenario


def _check_starts(s: Scenario, source: str) -> None:
    """No robot starts touching a wall, a machine, a vehicle (at t = 0) or another robot."""
    from cell.geometry import point_segment_distances
    from cell.motion import obstacle_state

    segments = s.wall_segments()
    vehicles = [(o.id, *obstacle_state(o, 0.0)[:2], o.radius_m) for o in s.obstacles]
    for i, r in enumerate(s.robots):
        where = f"robots[{i}].start"
        if segments.shape[0] and float(point_segment_distances(np.asarray(r.start), segments).min()) <= r.radius_m:
            raise _fail(source, where, f"robot {r.id} starts touching a wall or machine")
        inside = [m.id for m in s.machines if Polygon(m.polygon).contains(ShapelyPoint(r.start))]
        if inside:
            raise _fail(source, where, f"robot {r.id} starts inside machine {inside[0]}")
        for oid, x, y, rad in vehicles:
            if math.dist(r.start, (x, y)) <= r.radius_m + rad:
                raise _fail(source, where, f"robot {r.id} starts touching vehicle {oid}")
        for other in s.robots[:i]:
            if math.dist(r.start, other.start) <= r.radius_m + other.radius_m:
                raise _fail(source, where, f"robot {r.id} starts touching robot {other.id}")


def with_fleet(s: Scenario, n: int) -> Scenario:
    """``s`` with a fleet of ``n`` robots: its first ``n``, or all of them and more of the first
    one's kind (ids ``amr<k>``), each starting and parking at a depot station no robot starts at,
    in station order.

    Raises:
        ScenarioError: ``n`` < 1, or more robots than the scenario has robots and free depots.
    """
    where = f"{s.source}: fleet"
    if n < 1:
        raise ScenarioError(f"{where}: must be >= 1, got {n}")
    robots = list(s.robots[:n])
    taken = {r.start for r in s.robots}
    free = [st for st in s.stations if st.kind == "depot" and st.position not in taken]
    ids = {r.id for r in s.robots} | {o.id for o in s.obstacles}
    if n > len(s.robots) + len(free):
        raise ScenarioError(f"{s.source}: {n} robots do not fit: {len(s.robots)} robots and {len(free)} free depot "
                            "stations to start more at")
    k = len(robots)
    for st in free[: n - len(robots)]:
        k += 1
        while f"amr{k}" in ids:
            k += 1
        ids.add(f"amr{k}")
        robots.append(replace(s.robots[0], id=f"amr{k}", start=st.position, heading_rad=st.heading_rad,
                              goal=st.position, goal_station=None))
    out = replace(s, robots=tuple(robots))
    _check_starts(out, s.source)
    return out


def scenario_to_yaml_dict(s: Scenario) -> dict:
    """Back to file units (degrees); ``scenario_from_dict(scenario_to_yaml_dict(s)) == s``."""
    robots = []
    for r in s.robots:
        row: dict[str, Any] = {
            "id": r.id,
            "start": list(r.start),
            "heading": _rad_to_deg(r.heading_rad),
            "goal": r.goal_station if r.goal_station is not None else list(r.goal),
            "max_speed": r.max_speed_mps,
            "max_turn_rate": _rad_to_deg(r.max_turn_rate_radps),
        }
        if r.max_accel_mps2 is not None:
            row["max_accel"] = r.max_accel_mps2
        row["radius"] = r.radius_m
        robots.append(row)
    obstacles = []
    for o in s.obstacles:
        row = {"id": o.id}
        if o.waypoints is None:
            row["start"] = list(o.start or (0.0, 0.0))
            row["heading"] = _rad_to_deg(o.heading_rad or 0.0)
        else:
            row["waypoints"] = [list(p) for p in o.waypoints]
            row["repeat"] = o.repeat
        row["speed"] = o.speed_mps
        row["radius"] = o.radius_m
        if s.version >= 2:
            row["kind"] = o.kind
            row["route_known"] = o.route_known
        obstacles.append(row)
    out = {
        "version": s.version,
        "name": s.name,
        "description": s.description,
        "dt": s.dt_s,
        "duration": s.duration_s,
        "seed": s.seed,
        "goal_tolerance": s.goal_tolerance_m,
        "sonar": {
            "count": s.sonar.count,
            "beam_width": _rad_to_deg(s.sonar.beam_width_rad),
            "min_range": s.sonar.min_range_m,
            "max_range": s.sonar.max_range_m,
            "noise_std": s.sonar.noise_std_m,
            "dropout": s.sonar.dropout,
        },
        "robots": robots,
        "obstacles": obstacles,
        "walls": [[list(p) for p in w] for w in s.walls],
    }
    if s.version >= 2:
        out["stations"] = [{"id": st.id, "kind": st.kind, "pose": [st.x, st.y, _rad_to_deg(st.heading_rad)]}
                           for st in s.stations]
        out["machines"] = [{"id": m.id, "polygon": [list(p) for p in m.polygon]} for m in s.machines]
        if s.jobs:
            out["jobs"] = [{"id": j.id, "from": j.from_station, "to": j.to_station, "release": j.release_s,
                            "deadline": j.deadline_s, "load_s": j.load_s, "unload_s": j.unload_s} for j in s.jobs]
    return out


# --------------------------------------------------------------------------- files


def _scenario_dir() -> Path:
    return Path(str(resources.files("cell") / "scenarios"))


def list_scenarios() -> list[str]:
    """Names of the shipped scenarios (``cell/scenarios/*.yaml``), sorted."""
    return sorted(p.stem for p in _scenario_dir().glob("*.yaml"))


def _json_data(raw: str, label: str) -> Any:
    """A JSON scenario's content (no NaN or Infinity: they are not JSON)."""
    def constant(name: str) -> Any:
        raise ValueError(f"{name} is not a number JSON has")

    try:
        return json.loads(raw, parse_constant=constant)
    except json.JSONDecodeError as exc:
        raise ScenarioError(f"{label}: line {exc.lineno}: JSON syntax error: {exc.msg}") from None
    except ValueError as exc:
        raise ScenarioError(f"{label}: {exc}") from None


def load_scenario(name_or_path: str | os.PathLike) -> Scenario:
    """Load a shipped scenario by name (``"table1"``) or a YAML (or JSON, ``.json``) file by path.

    Raises:
        ScenarioError: Unknown name, missing file, YAML or JSON syntax error or invalid content.
    """
    text = os.fspath(name_or_path)
    path = Path(text)
    is_path = path.suffix in (".yaml", ".yml", ".json") or os.sep in text or path.exists()
    if not is_path:
        path = _scenario_dir() / f"{text}.yaml"
        if not path.is_file():
            shipped = ", ".join(list_scenarios())
            raise ScenarioError(f"{text}: unknown scenario name; shipped: {shipped}")
    label = path.name if not is_path else text
    try:
        raw = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ScenarioError(f"{label}: file not found") from None
    except UnicodeDecodeError as exc:
        raise ScenarioError(f"{label}: not a UTF-8 text file (byte {exc.start}: {exc.reason})") from None
    except OSError as exc:
        raise ScenarioError(f"{label}: cannot read: {exc.strerror}") from None
    if path.suffix == ".json":  # the same schema as JSON: 100,000 walls load ~10x faster than as YAML
        return scenario_from_dict(_json_data(raw, label), source=label)
    try:
        data = safe_yaml(raw)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f"line {mark.line + 1}" if mark is not None else "<yaml>"
        problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
        raise ScenarioError(f"{label}: {where}: YAML syntax error: {problem}") from None
    return scenario_from_dict(data, source=label)
