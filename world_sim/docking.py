"""Transport jobs in the world: which load is on which robot, decided by the truth alone.

A robot's command names the job it works on and whether it stands docked for it; the world
loads a job onto a robot only when the robot stands still (``DOCK_SPEED_MPS``) within the goal
tolerance of the job's ``from`` station, after the job's release, for ``load_s`` of
uninterrupted sim time, with nothing else on board; it unloads it likewise at the ``to``
station. Until it is loaded, a job goes to whichever robot names it (the workcell may give a
job to another robot when the first stops); once loaded, only its carrier can unload it. A dock that is broken off (the robot moves or drifts away) starts again from zero. The
book keeps each job's times, which robot carried it, and each robot's busy time, for the
summary's production metrics.

    book = JobBook(scenario)
    events = book.step(t, dt, "amr1", x, y, v, job="job01", dock=True)   # -> [("loaded", "job01")]
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from cell.scenario import JobSpec, Scenario

__all__ = ["DOCK_SPEED_MPS", "JobBook", "JobTruth"]

DOCK_SPEED_MPS = 0.02  # [m/s] at most this fast counts as standing still at a station
TIME_TOL_S = 1e-9  # [s]


@dataclass
class JobTruth:
    """One job's history as the world saw it (times [s] are sim times, None: not yet)."""

    spec: JobSpec
    robot_id: str | None = None  # the robot that first worked on it
    t_start_s: float | None = None  # its first tick on it (driving to the pickup)
    t_load_start_s: float | None = None  # the dock that loaded it began
    t_loaded_s: float | None = None
    t_unload_start_s: float | None = None
    t_delivered_s: float | None = None

    def record(self, t_end_s: float) -> dict:
        """The job as summary.json lists it; late: delivered after its deadline, or not
        delivered by ``t_end_s`` when the deadline has passed."""
        s = self.spec
        done = self.t_delivered_s
        late = (done - s.deadline_s > TIME_TOL_S) if done is not None else t_end_s > s.deadline_s
        return {"id": s.id, "from_station": s.from_station, "to_station": s.to_station, "release_s": s.release_s,
                "deadline_s": s.deadline_s, "load_s": s.load_s, "unload_s": s.unload_s, "robot_id": self.robot_id,
                "t_start_s": self.t_start_s, "t_load_start_s": self.t_load_start_s, "t_loaded_s": self.t_loaded_s,
                "t_unload_start_s": self.t_unload_start_s, "t_delivered_s": done,
                "lateness_s": None if done is None else done - s.deadline_s, "late": late}


@dataclass
class _Dock:
    job_id: str
    phase: str  # 'load' | 'unload'
    since_s: float
    docked_s: float = 0.0


@dataclass
class _RobotBook:
    cargo: str | None = None
    last_delivered: str | None = None
    dock: _Dock | None = None
    busy_ticks: int = 0  # ticks its command named a job not yet delivered
    ticks: int = 0
    delivered: int = 0
    dock_refused: int = 0  # ticks it asked to dock where it could not (wrong job, robot or station)
    jobs: list[str] = field(default_factory=list)


class JobBook:
    """The jobs of a scenario and their state (see the module docstring)."""

    def __init__(self, scenario: Scenario) -> None:
        self.tolerance_m = scenario.goal_tolerance_m
        self._stations = {s.id: s.position for s in scenario.stations}
        self.jobs = {j.id: JobTruth(j) for j in scenario.jobs}
        self.robots = {r.id: _RobotBook() for r in scenario.robots}

    @property
    def all_delivered(self) -> bool:
        return bool(self.jobs) and all(j.t_delivered_s is not None for j in self.jobs.values())

    def settled(self, running: set[str]) -> bool:
        """Nothing more can be delivered: every job is, or its load is on a robot that stopped."""
        return bool(self.jobs) and all(
            j.t_delivered_s is not None or (j.t_loaded_s is not None and j.robot_id not in running)
            for j in self.jobs.values())

    def cargo(self, robot_id: str) -> str | None:
        return self.robots[robot_id].cargo

    def last_delivered(self, robot_id: str) -> str | None:
        return self.robots[robot_id].last_delivered

    def docked_s(self, robot_id: str) -> float:
        dock = self.robots[robot_id].dock
        return 0.0 if dock is None else dock.docked_s

    def step(self, t: float, dt: float, robot_id: str, x: float, y: float, v: float, job: str | None,
             dock: bool) -> list[tuple[str, str]]:
        """One tick of robot ``robot_id`` ending at sim time ``t`` at (x, y) with speed v; its
        command named ``job`` (docked if ``dock``). Returns the events: ("loaded" | "delivered", job id)."""
        book = self.robots[robot_id]
        book.ticks += 1
        truth = self.jobs.get(job) if job is not None else None
        carried_by_other = truth is not None and truth.t_loaded_s is not None and truth.robot_id != robot_id
        if truth is None or truth.t_delivered_s is not None or carried_by_other:
            if dock:
                book.dock_refused += 1
            book.dock = None
            return []
        book.busy_ticks += 1
        if truth.robot_id != robot_id:  # its first robot, or another one (the workcell gave it to another
            if truth.robot_id is not None:  # robot before the load was picked up)
                self.robots[truth.robot_id].jobs.remove(truth.spec.id)
            truth.robot_id, truth.t_start_s, truth.t_load_start_s = robot_id, t - dt, None
            book.jobs.append(truth.spec.id)
        if not dock:
            book.dock = None
            return []
        spec = truth.spec
        if book.cargo == spec.id:
            phase, station = "unload", spec.to_station
        elif book.cargo is None and truth.t_loaded_s is None:
            phase, station = "load", spec.from_station
        else:  # something else on board
            book.dock_refused += 1
            book.dock = None
            return []
        sx, sy = self._stations[station]
        ready = t - dt >= spec.release_s - TIME_TOL_S or phase == "unload"
        if not ready or abs(v) > DOCK_SPEED_MPS or math.hypot(x - sx, y - sy) > self.tolerance_m:
            book.dock = None  # not (or no longer) docked: it starts again from zero
            return []
        if book.dock is None or (book.dock.job_id, book.dock.phase) != (spec.id, phase):
            book.dock = _Dock(spec.id, phase, t - dt)
            if phase == "load":
                truth.t_load_start_s = t - dt
            else:
                truth.t_unload_start_s = t - dt
        book.dock.docked_s += dt
        need = spec.load_s if phase == "load" else spec.unload_s
        if book.dock.docked_s < need - TIME_TOL_S:
            return []
        book.dock = None
        if phase == "load":
            book.cargo, truth.t_loaded_s = spec.id, t
            return [("loaded", spec.id)]
        book.cargo, book.last_delivered, truth.t_delivered_s = None, spec.id, t
        book.delivered += 1
        return [("delivered", spec.id)]

    def summary(self, t_end_s: float, path_m: dict[str, float], bound_per_h: float | None = None) -> dict:
        """Production metrics at sim time ``t_end_s``: the jobs, totals and each robot's share;
        throughput is jobs delivered per hour up to the last delivery (the run's end when none
        is), next to ``bound_per_h``, the fleet's with the floor to itself."""
        records = [j.record(t_end_s) for j in self.jobs.values()]
        done = [r for r in records if r["t_delivered_s"] is not None]
        lateness = [r["lateness_s"] for r in done]
        span = t_end_s if len(done) < len(records) else max(r["t_delivered_s"] for r in done)
        throughput = len(done) * 3600.0 / span if span > 0 else None
        return {
            "released": sum(r["release_s"] <= t_end_s + TIME_TOL_S for r in records),
            "completed": len(done),
            "late": sum(r["late"] for r in records),
            "total": len(records),
            "throughput_per_h": throughput,
            "throughput_bound_per_h": bound_per_h,
            "throughput_ratio": throughput / bound_per_h if throughput is not None and bound_per_h else None,
            "lateness_mean_s": sum(lateness) / len(lateness) if lateness else None,
            "lateness_max_s": max(lateness) if lateness else None,
            "tardiness_mean_s": sum(max(0.0, x) for x in lateness) / len(lateness) if lateness else None,
            "makespan_s": max((r["t_delivered_s"] for r in done), default=None),
            "robots": {rid: {"jobs": list(b.jobs), "delivered": b.delivered,
                             "utilisation": b.busy_ticks / b.ticks if b.ticks else 0.0,
                             "distance_m": path_m.get(rid, 0.0), "dock_refused": b.dock_refused}
                       for rid, b in self.robots.items()},
            "jobs": records,
        }
