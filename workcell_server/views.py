"""What the workcell planners read and return: robot and mover views in, one decision per robot out.

Plain frozen records in SI units, each stamped with the sim time of its report, shared by the
paper's planner (workcell_server.planner), the velocity-obstacle baseline (workcell_server.vo),
the node and the tuning loop. Built by keyword.

    robot = RobotView(id="amr1", t_s=0.0, x=0.0, y=0.0, theta=0.0, v=0.3, omega=0.0, goal=(5.0, 0.0),
                      max_speed_mps=0.3, max_turn_rate_radps=1.7, max_accel_mps2=0.5, radius_m=0.25)
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class RobotView:
    """A robot as last reported, stamped with sim time t_s [s]."""

    id: str
    t_s: float  # [s] time of the report
    x: float  # [m]
    y: float  # [m]
    theta: float  # [rad] CCW from +x
    v: float  # [m/s] forward speed
    omega: float  # [rad/s] turn rate
    goal: tuple[float, float]  # [m]
    max_speed_mps: float
    max_turn_rate_radps: float
    max_accel_mps2: float | None  # None: speed may change over the full range in one period
    radius_m: float


@dataclass(frozen=True)
class MoverView:
    """A moving obstacle with known constant velocity, stamped with sim time t_s [s]."""

    id: str
    t_s: float  # [s]
    x: float  # [m]
    y: float  # [m]
    vx: float  # [m/s]
    vy: float  # [m/s]
    radius_m: float


@dataclass(frozen=True)
class PlanAdvice:
    """A short time-stamped plan: point k at sim time ``t0_s + k dt_s`` [m], speed there [m/s]."""

    t0_s: float
    dt_s: float
    xy: tuple[tuple[float, float], ...]
    v: tuple[float, ...]


@dataclass(frozen=True)
class Decision:
    """The workcell computer's advice for one robot at t_effect_s.

    v_mps / omega_radps are the chosen control when triggered, else the robot's extrapolated
    current control (cost 0.0, no subgoal). ``fallback`` marks a triggered search where no
    candidate raised C_i (the max C_i(t+1) candidate was taken). ``data_age_s`` is
    t_effect_s - t_s of the robot's own report; ``mover_age_s`` the same for every mover.
    """

    robot_id: str
    triggered: bool
    target_id: str | None  # mover i with the smallest C (None if nothing approaches)
    c_now: dict[str, float]  # [s] C_j(t) for every mover j after extrapolation, inf allowed
    c_next: dict[str, float]  # [s] C_j(t+1) under the chosen control (empty if not triggered)
    v_mps: float
    omega_radps: float
    cost: float
    subgoal: tuple[float, float] | None  # [m]
    advised_speed_mps: float | None
    valid_until_s: float | None  # [s] sim time after which the subgoal is stale
    fallback: bool = False
    data_age_s: float = 0.0  # [s]
    mover_age_s: dict[str, float] | None = None  # [s] per mover id (movers and other robots)
    plan: PlanAdvice | None = None  # the plan behind the subgoal, when the strategy makes one
