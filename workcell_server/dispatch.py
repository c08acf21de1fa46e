"""Dispatching transport jobs to a fleet: the workcell computer's production schedule.

Policy: **earliest deadline first, auctioned to the idle robots by finish time**, in the manner
of Open-RMF's task dispatcher (each robot bids the time at which it would finish the job, the
lowest bid wins). Every tick, the released jobs not yet taken are offered in order of deadline
(then release, then id); each idle robot that is running and has been heard from within
``silent_s`` bids ``t + travel(robot -> from) + load_s + travel(from -> to) + unload_s``
(travel: route length through the layout / top speed); the lowest bid takes the job. EDF keeps
lateness low when the fleet falls behind; bidding by finish time sends the nearest robot, so
the empty drives are short.

Docks are bound one job at a time: a job's ``from`` station from its assignment until the load
is on board and the robot has left it (``station_release_m``), its ``to`` station from its
assignment until it is delivered; a job whose stations are not both free waits in the queue and
the robots take the next one. So no two robots queue at one dock, and no robot waits holding one.
(Binding the ``to`` station only when the load is on board, the loaded robot waiting at the
pickup while its dock is busy, delivered fewer jobs per hour on shop_floor_fleet: 135 against 143.)

A job is done as legs, one :class:`Order` at a time: ``pickup`` (drive to ``from``, dock while
the world loads it), then ``dropoff`` (drive to ``to``, dock while it unloads). The next leg is
ordered only when a report says the last one is done (the load on board, or unloaded), so a
robot that loses the link finishes its leg and waits. An idle robot away from its park place is
sent there (``park``), and a park is cut short by a new job. A robot that stops running (a
collision) gives back a job whose load it has not picked up. Pure logic, no bus.

    fleet = Dispatcher(scenario, travel_s=lambda a, b, robot: math.dist(a, b) / robot.max_speed_mps)
    orders = fleet.update(t, [FleetRobot(...), ...])    # tasks to (re)send this tick
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

from cell.scenario import JobSpec, Scenario

log = logging.getLogger(__name__)
Point = tuple[float, float]


@dataclass(frozen=True)
class DispatchConfig:
    station_release_m: float = 1.0  # [m] a loaded robot this far from its pickup station frees it
    silent_s: float = 3.0  # [s] a robot whose newest report is older than this gets no new job
    park_slack_m: float = 0.5  # [m] an idle robot farther than this from its park place is sent there


@dataclass(frozen=True)
class FleetRobot:
    """What the dispatcher needs of a robot's newest report."""

    id: str
    t_s: float  # [s] report time
    x: float  # [m]
    y: float  # [m]
    task_id: int  # the task it holds (0: none)
    task_state: str  # none | driving | docking | done
    cargo: str | None  # job on board
    last_delivered: str | None
    max_speed_mps: float
    radius_m: float
    running: bool = True
    goal: Point | None = None  # [m] where it drives to (its report's goal)


@dataclass(frozen=True)
class Order:
    """One task for one robot (the node sends it as a ``Task`` until a report holds it)."""

    robot_id: str
    task_id: int
    kind: str  # pickup | dropoff | park
    job_id: str | None
    station: str | None
    x: float  # [m]
    y: float  # [m]
    dwell_s: float
    t_s: float  # [s] when it was ordered


@dataclass
class _Robot:
    park: Point
    order: Order | None = None
    job: str | None = None  # the job it is bound to
    next_task: int = 1
    held_task: int = 0  # the newest task id its reports held (a restarted workcell numbers on from it)


@dataclass
class _Job:
    spec: JobSpec
    state: str = "queued"  # queued | pickup | carrying | delivered | lost (its robot: _Robot.job)


@dataclass
class DispatchStats:
    assignments: list[dict] = field(default_factory=list)  # {job, robot, t_s, bid_s}
    orders: int = 0  # tasks ordered (not counting resends)
    resends: int = 0
    returned: int = 0  # jobs given back by a robot that stopped running


class Dispatcher:
    """The job queue and the robots' legs (see the module docstring).

    Args:
        scenario: The cell with its stations, jobs and robots (their goals are their park places).
        travel_s: Travel time [s] from a point to a point for a robot (its ``FleetRobot``); the
            node passes route length through the layout over top speed.
        config: Parameters.
    """

    def __init__(self, scenario: Scenario, travel_s: Callable[[Point, Point, FleetRobot], float] | None = None,
                 config: DispatchConfig | None = None) -> None:
        self.config = config or DispatchConfig()
        self._stations = {s.id: s.position for s in scenario.stations}
        self._jobs = {j.id: _Job(j) for j in scenario.jobs}
        self._robots = {r.id: _Robot(park=tuple(r.goal)) for r in scenario.robots}
        self._travel = travel_s or (lambda a, b, r: math.dist(a, b) / r.max_speed_mps)
        self._busy: dict[str, str] = {}  # station id -> job id holding it
        self.stats = DispatchStats()

    def job_state(self, job_id: str) -> str:
        return self._jobs[job_id].state

    def update(self, t: float, robots: Sequence[FleetRobot]) -> list[Order]:
        """One round at sim time ``t``: learn from the reports, give out released jobs, and
        return every order a robot does not hold yet (new ones and resends)."""
        known = [r for r in robots if r.id in self._robots]
        for r in known:
            self._learn(t, r)
        self._assign(t, [r for r in known if self._idle(t, r)])
        for r in known:
            self._park_if_idle(t, r)
        out = []
        for r in known:
            order = self._robots[r.id].order
            if order is not None and r.running and r.task_id < order.task_id:
                if order.t_s < t:
                    self.stats.resends += 1
                out.append(order)
        return out

    # -- what the reports say -----------------------------------------------------------------
    def _learn(self, t: float, r: FleetRobot) -> None:
        rob = self._robots[r.id]
        rob.held_task = max(rob.held_task, r.task_id)
        job = self._jobs.get(rob.job) if rob.job is not None else None
        if not r.running:
            if job is not None and job.state == "pickup" and r.cargo != job.spec.id:
                self._give_back(job, r.id)
            elif job is not None and job.state != "delivered":
                log.warning("%s stopped with %s on board: the job is lost", r.id, job.spec.id)
                job.state = "lost"
                self._free(job)
            rob.job, rob.order = None, None
            return
        if job is None:
            if rob.order is not None and rob.order.kind == "park" and r.task_id == rob.order.task_id \
                    and r.task_state == "done":
                rob.order = None  # parked
            return
        spec = job.spec
        if job.state == "pickup" and r.cargo == spec.id:
            job.state = "carrying"
            rob.order = self._order(t, r.id, "dropoff", spec, spec.to_station, spec.unload_s)
            log.info("t=%.1f s: %s loaded %s; to %s", t, r.id, spec.id, spec.to_station)
        if job.state == "carrying" and self._busy.get(spec.from_station) == spec.id:
            sx, sy = self._stations[spec.from_station]
            if math.hypot(r.x - sx, r.y - sy) > self.config.station_release_m:
                del self._busy[spec.from_station]
        if job.state == "carrying" and r.last_delivered == spec.id:
            job.state = "delivered"
            self._free(job)
            rob.job, rob.order = None, None
            log.info("t=%.1f s: %s delivered %s", t, r.id, spec.id)

    def _give_back(self, job: _Job, robot_id: str) -> None:
        log.warning("%s stopped before loading %s: the job goes back to the queue", robot_id, job.spec.id)
        job.state = "queued"
        self.stats.returned += 1
        self._free(job)

    def _free(self, job: _Job) -> None:
        """Unbind the stations ``job`` holds."""
        for sid in (job.spec.from_station, job.spec.to_station):
            if self._busy.get(sid) == job.spec.id:
                del self._busy[sid]

    # -- giving out jobs ----------------------------------------------------------------------
    def _idle(self, t: float, r: FleetRobot) -> bool:
        rob = self._robots[r.id]
        parking = rob.order is None or rob.order.kind == "park"
        return r.running and rob.job is None and parking and r.cargo is None and t - r.t_s <= self.config.silent_s

    def _assign(self, t: float, idle: list[FleetRobot]) -> None:
        queue = sorted((j for j in self._jobs.values() if j.state == "queued" and j.spec.release_s <= t + 1e-9),
                       key=lambda j: (j.spec.deadline_s, j.spec.release_s, j.spec.id))
        for job in queue:
            if not idle:
                return
            spec = job.spec
            if spec.from_station in self._busy or spec.to_station in self._busy:
                continue
            src, dst = self._stations[spec.from_station], self._stations[spec.to_station]
            bids = [(t + self._travel((r.x, r.y), src, r) + spec.load_s + self._travel(src, dst, r) + spec.unload_s,
                     i, r) for i, r in enumerate(idle)]
            bid, _, winner = min(bids, key=lambda b: (b[0], b[1]))
            idle.remove(winner)
            job.state = "pickup"
            self._busy[spec.from_station] = self._busy[spec.to_station] = spec.id
            rob = self._robots[winner.id]
            rob.job = spec.id
            rob.order = self._order(t, winner.id, "pickup", spec, spec.from_station, spec.load_s)
            self.stats.assignments.append({"job": spec.id, "robot": winner.id, "t_s": t, "bid_s": bid})
            log.info("t=%.1f s: %s -> %s (%s to %s, finish bid %.1f s)", t, spec.id, winner.id, spec.from_station,
                     spec.to_station, bid)

    def _park_if_idle(self, t: float, r: FleetRobot) -> None:
        rob = self._robots[r.id]
        if not r.running or rob.job is not None or rob.order is not None:
            return
        if math.hypot(r.x - rob.park[0], r.y - rob.park[1]) > self.config.park_slack_m:
            rob.order = self._order(t, r.id, "park", None, None, 0.0, at=rob.park)

    def _order(self, t: float, robot_id: str, kind: str, spec: JobSpec | None, station: str | None,
               dwell_s: float, at: Point | None = None) -> Order:
        rob = self._robots[robot_id]
        x, y = at if at is not None else self._stations[station or ""]
        task_id = max(rob.next_task, rob.held_task + 1)
        order = Order(robot_id, task_id, kind, spec.id if spec else None, station, x, y, dwell_s, t)
        rob.next_task = task_id + 1
        self.stats.orders += 1
        return order

    def as_dict(self) -> dict:
        """What workcell.json says of the dispatch."""
        s = self.stats
        return {"policy": "edf+finish-time-auction", "assignments": list(s.assignments), "orders": s.orders,
                "resends": s.resends, "returned": s.returned,
                "jobs": {jid: j.state for jid, j in self._jobs.items()}}
