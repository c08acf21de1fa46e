"""Typed messages of the shared-control bus: one frozen pydantic model per message type.

Every message carries the same header (schema version, type tag, sender id, per-sender sequence
number, sim time stamp [s], wall time stamp [s since the epoch]). Quantities are SI: metres,
seconds, radians, angles CCW from +x. The ``type`` field is the discriminator the codec uses.

    msg = RobotState(sender="world", seq=1, t_sim=0.1, robot_id="amr1", tick=1, x=3.0, y=0.13,
                     theta=1.5708, v=0.3, omega=0.0)
"""

from __future__ import annotations

import math
from typing import Annotated, Literal

from pydantic import AfterValidator, BaseModel, ConfigDict, Field, model_validator

SCHEMA_VERSION = 1  # bump when a field changes meaning; decoders refuse newer versions

Finite = Annotated[float, Field(allow_inf_nan=False)]
NonNegFinite = Annotated[float, Field(ge=0.0, allow_inf_nan=False)]
Ident = Annotated[str, Field(min_length=1, max_length=64, pattern=r"^[A-Za-z0-9_.-]+$")]


def _not_nan(value: float) -> float:
    if math.isnan(value):
        raise ValueError("must not be NaN")
    return value


# A collision index [s]: +inf is meaningful (receding pair), NaN is not.
CollisionIndex = Annotated[float, AfterValidator(_not_nan)]
Point = tuple[Finite, Finite]


class Header(BaseModel):
    """Fields common to every message."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    schema_version: Annotated[int, Field(ge=1)] = SCHEMA_VERSION
    sender: Ident
    seq: Annotated[int, Field(ge=0)] = 0
    t_sim: NonNegFinite = 0.0  # [s] sim time the content refers to
    t_wall: Finite = 0.0  # [s] wall clock (time.time()) when it was sent


class Tick(Header):
    """World -> all: a new world tick; every robot's state and scan of it went out before it."""

    type: Literal["tick"] = "tick"
    tick: Annotated[int, Field(ge=0)]
    dt_s: Annotated[float, Field(gt=0.0, allow_inf_nan=False)]
    mode: Literal["lockstep", "realtime"] = "lockstep"
    robots: tuple[Ident, ...] = ()
    obstacles: tuple[Ident, ...] = ()
    workcell: bool = True  # whether the world waits for the workcell's TickDone (lockstep)
    workcell_since: Annotated[int, Field(ge=0)] = 0  # first tick with a TickDone (later after a rejoin)
    final: bool = False  # the run is over; no more ticks follow


class RobotState(Header):
    """World -> agent (onboard): the robot's odometry."""

    type: Literal["robot_state"] = "robot_state"
    robot_id: Ident
    tick: Annotated[int, Field(ge=0)]
    x: Finite  # [m]
    y: Finite  # [m]
    theta: Finite  # [rad]
    v: Finite  # [m/s]
    omega: Finite  # [rad/s]
    status: Literal["running", "reached", "collision", "timeout"] = "running"
    cargo: Ident | None = None  # the job whose load is on board (production runs)
    last_delivered: Ident | None = None  # the job this robot unloaded last
    dock_s: NonNegFinite = 0.0  # [s] docked so far for the load or unload under way


class SonarScan(Header):
    """World -> agent (onboard): one range per sensor, sensor 0 forward, CCW."""

    type: Literal["sonar_scan"] = "sonar_scan"
    robot_id: Ident
    tick: Annotated[int, Field(ge=0)]
    ranges: Annotated[tuple[NonNegFinite, ...], Field(min_length=1, max_length=256)]  # [m]


class VelocityCommand(Header):
    """Agent -> world: the paper's jog mode, a forward speed with a turn rate on top."""

    type: Literal["velocity_command"] = "velocity_command"
    robot_id: Ident
    tick: Annotated[int, Field(ge=0)]  # the world tick this command answers
    v: Finite  # [m/s]
    omega: Finite  # [rad/s]
    subgoal: Point | None = None  # [m] the workcell subgoal applied this tick, if any
    planner: str = ""
    pattern: int | None = None  # SOM pattern the fuzzy planner classified, if any
    job: Ident | None = None  # the transport job the robot works on (production runs)
    dock: bool = False  # it stands at the job's station to load or unload it


class RobotReport(Header):
    """Agent -> workcell over the wireless link: pose, velocity, goal, mode and limits."""

    type: Literal["robot_report"] = "robot_report"
    robot_id: Ident
    tick: Annotated[int, Field(ge=0)]
    x: Finite
    y: Finite
    theta: Finite
    v: Finite
    omega: Finite
    goal: Point
    mode: Literal["goal", "subgoal", "stopped", "done"] = "goal"
    max_speed: NonNegFinite  # [m/s]
    max_turn_rate: NonNegFinite  # [rad/s]
    max_accel: NonNegFinite | None = None  # [m/s^2], None = unlimited
    radius: NonNegFinite  # [m]
    route_version: Annotated[int, Field(ge=0)] = 0  # version of the route it follows (0 = none)
    task_id: Annotated[int, Field(ge=0)] = 0  # the Task it holds (0 = none)
    task_state: Literal["none", "driving", "docking", "done"] = "none"  # how far it is with it
    cargo: Ident | None = None  # the job whose load is on board
    last_delivered: Ident | None = None  # the job it unloaded last


MAX_TRACKS = 256  # tracks in one ObstacleTracks message (a tick with more is sent in several)


class ObstacleTracks(Header):
    """World -> workcell: the moving obstacles of one tick, in columns (one message, not one per
    obstacle: a tick of a floor with 100 vehicles is one publish, one decode)."""

    type: Literal["obstacle_tracks"] = "obstacle_tracks"
    tick: Annotated[int, Field(ge=0)]
    ids: Annotated[tuple[Ident, ...], Field(max_length=MAX_TRACKS)]
    x: Annotated[tuple[Finite, ...], Field(max_length=MAX_TRACKS)]  # [m]
    y: Annotated[tuple[Finite, ...], Field(max_length=MAX_TRACKS)]  # [m]
    vx: Annotated[tuple[Finite, ...], Field(max_length=MAX_TRACKS)]  # [m/s]
    vy: Annotated[tuple[Finite, ...], Field(max_length=MAX_TRACKS)]  # [m/s]
    radius: Annotated[tuple[NonNegFinite, ...], Field(max_length=MAX_TRACKS)]  # [m]

    @model_validator(mode="after")
    def _columns(self) -> ObstacleTracks:
        n = len(self.ids)
        for name in ("x", "y", "vx", "vy", "radius"):
            if len(getattr(self, name)) != n:
                raise ValueError(f"{name} has {len(getattr(self, name))} values for {n} ids")
        if len(set(self.ids)) != n:
            raise ValueError("an obstacle id appears twice")
        return self


MAX_PLAN_POINTS = 64


class Subgoal(Header):
    """Workcell -> agent over the wireless link: steer for this virtual subgoal until valid_until.

    With a plan (``plan_xy`` non-empty), the advice is a short time-stamped path with a speed
    profile: point k is where the robot should be at sim time ``plan_t0 + k * plan_dt``, at speed
    ``plan_v[k]``. The agent follows it by its own clock, so a late or lost packet leaves it with
    a plan that still says where to be when; ``x``, ``y`` and ``advised_speed`` are the plan's
    point and speed one look-ahead on, for a reader that ignores plans.
    """

    type: Literal["subgoal"] = "subgoal"
    robot_id: Ident
    tick: Annotated[int, Field(ge=0)] = 0  # the world tick the advice was computed at
    x: Finite  # [m]
    y: Finite  # [m]
    advised_speed: NonNegFinite  # [m/s]
    valid_until: NonNegFinite  # [s] sim time
    target_id: Ident | None = None  # obstacle with the smallest collision index
    c_min: CollisionIndex = math.inf  # [s]
    indices: dict[Ident, CollisionIndex] = Field(default_factory=dict)  # C_j(t) [s] per obstacle
    plan_t0: NonNegFinite | None = None  # [s] sim time of the plan's first point
    plan_dt: Annotated[float, Field(gt=0.0, le=10.0, allow_inf_nan=False)] | None = None  # [s] between points
    plan_xy: Annotated[tuple[Point, ...], Field(max_length=MAX_PLAN_POINTS)] = ()  # [m]
    plan_v: Annotated[tuple[NonNegFinite, ...], Field(max_length=MAX_PLAN_POINTS)] = ()  # [m/s]

    @model_validator(mode="after")
    def _plan_complete(self) -> Subgoal:
        if self.plan_xy or self.plan_v or self.plan_t0 is not None or self.plan_dt is not None:
            if len(self.plan_xy) < 2 or len(self.plan_v) != len(self.plan_xy):
                raise ValueError("a plan needs plan_xy of at least 2 points and one plan_v per point")
            if self.plan_t0 is None or self.plan_dt is None:
                raise ValueError("a plan needs plan_t0 and plan_dt")
        return self

    @property
    def has_plan(self) -> bool:
        return bool(self.plan_xy)


class Route(Header):
    """Workcell -> agent over the wireless link: the way to the goal through the cell's aisles.

    The agent holds the newest version and follows it by itself (a look-ahead point along it is
    its dead-reckoning target), so a late or lost packet changes nothing until a new version
    arrives. A route that is the straight line to the goal is never sent.
    """

    type: Literal["route"] = "route"
    robot_id: Ident
    tick: Annotated[int, Field(ge=0)] = 0  # the world tick it was planned at
    version: Annotated[int, Field(ge=1)]  # increases with every re-plan for this robot
    valid_from: NonNegFinite  # [s] sim time from which it replaces the previous version
    goal: Point  # [m] the goal it leads to (its last waypoint)
    waypoints: Annotated[tuple[Point, ...], Field(min_length=2, max_length=512)]  # [m], start first
    reason: Literal["plan", "replan", "stall"] = "plan"


class Task(Header):
    """Workcell -> agent over the wireless link: the robot's next leg of work.

    ``pickup``: drive to the job's ``from`` station at (x, y) and dock there until the load is on
    board; ``dropoff``: drive to its ``to`` station and dock until it is unloaded; ``park``: drive
    to (x, y) and wait. The agent holds the newest ``task_id`` and says in its reports how far it
    is; the workcell sends the task again until a report holds it, so a lost packet only delays it.
    """

    type: Literal["task"] = "task"
    robot_id: Ident
    tick: Annotated[int, Field(ge=0)] = 0  # the world tick it was assigned at
    task_id: Annotated[int, Field(ge=1)]  # increases with every task for this robot
    kind: Literal["pickup", "dropoff", "park"]
    job_id: Ident | None = None  # pickup and dropoff: the job
    station: Ident | None = None  # the station at (x, y), if any
    x: Finite  # [m] where to go
    y: Finite  # [m]
    dwell_s: NonNegFinite = 0.0  # [s] how long the load or unload takes (the world decides when it is done)

    @model_validator(mode="after")
    def _job_legs(self) -> Task:
        if self.kind != "park" and (self.job_id is None or self.station is None):
            raise ValueError(f"a {self.kind} task needs job_id and station")
        return self


class TickDone(Header):
    """Workcell -> world (lockstep): the workcell has finished its work for this tick."""

    type: Literal["tick_done"] = "tick_done"
    tick: Annotated[int, Field(ge=0)]
    subgoals: dict[Ident, Annotated[int, Field(ge=0)]] = Field(default_factory=dict)  # sent this tick per robot
    routes: dict[Ident, Annotated[int, Field(ge=0)]] = Field(default_factory=dict)  # sent this tick per robot
    tasks: dict[Ident, Annotated[int, Field(ge=0)]] = Field(default_factory=dict)  # sent this tick per robot


class Heartbeat(Header):
    """Any process -> all: alive, with a one-word status."""

    type: Literal["heartbeat"] = "heartbeat"
    role: Literal["world", "agent", "workcell", "harness"]
    status: str = "ok"


Message = (Tick | RobotState | SonarScan | VelocityCommand | RobotReport | ObstacleTracks | Subgoal | Route | Task
           | TickDone | Heartbeat)
MESSAGE_TYPES: tuple[type[Header], ...] = (
    Tick,
    RobotState,
    SonarScan,
    VelocityCommand,
    RobotReport,
    ObstacleTracks,
    Subgoal,
    Route,
    Task,
    TickDone,
    Heartbeat,
)
