"""In-process closed loop: World truth -> planner views -> decide() -> simple agent -> step.

No bus: each tick the loop builds RobotView / MoverView from the world's ground truth (or from
truth ``delay_s`` old, stamped with its own time, to emulate report latency), asks the
WorkcellPlanner for advice at ``t_effect`` (= now when compensating, else the stale stamp),
and drives every robot with a proportional heading agent: steer at the held subgoal while it
is valid (else at the goal), turn rate = clip(gain * heading error, +-w_max), speed =
min(v_max, advised speed) while advised, else v_max. Used to choose the planner defaults.

    result = run_closed_loop(load_scenario("table1"), load_workcell_config(), delay_s=0.2)
    print(result.outcome, result.robots["amr1"].time_to_goal_s)
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

from cell.scenario import Scenario
from workcell_server.config import WorkcellConfig
from workcell_server.planner import WorkcellPlanner
from workcell_server.views import Decision, MoverView, RobotView
from world_sim.world import Command, World

STAMP_TOL_S = 1e-9  # [s] slack when picking the truth snapshot that is delay_s old
DEFAULT_HEADING_GAIN_PER_S = 5.0  # [1/s] agent turn rate per rad of heading error


@dataclass(frozen=True)
class RobotOutcome:
    """What happened to one robot in a closed-loop run."""

    outcome: str  # reached | collision | timeout | running
    time_to_goal_s: float | None
    min_clearance_m: float
    interventions: int  # ticks with a workcell subgoal being followed
    episodes: int  # distinct stretches of such ticks
    triggers: int  # decide() calls that triggered for this robot
    fallbacks: int  # triggered decisions where no candidate raised C_i


@dataclass(frozen=True)
class LoopResult:
    """Closed-loop run summary; ``outcome`` is the world's overall outcome."""

    outcome: str
    sim_time_s: float
    robots: dict[str, RobotOutcome]


def _heading_agent(
    truth, goal: tuple[float, float], target: tuple[float, float], v_max: float,
    w_max: float, advised: float | None, gain_per_s: float,
) -> tuple[float, float]:
    """Proportional heading control toward ``target``; returns (v [m/s], omega [rad/s])."""
    bearing = math.atan2(target[1] - truth.y, target[0] - truth.x)
    err = math.remainder(bearing - truth.theta, 2.0 * math.pi)
    omega = max(-w_max, min(w_max, gain_per_s * err))
    v = v_max if advised is None else min(v_max, advised)
    return v, omega


def _views(world: World, scenario: Scenario, stamp_s: float) -> tuple[list, list]:
    """Planner views of the world's current truth, stamped ``stamp_s``."""
    specs = {r.id: r for r in scenario.robots}
    robots = [
        RobotView(
            id=s.id, t_s=stamp_s, x=s.x, y=s.y, theta=s.theta, v=s.v, omega=s.omega,
            goal=specs[s.id].goal, max_speed_mps=specs[s.id].max_speed_mps,
            max_turn_rate_radps=specs[s.id].max_turn_rate_radps,
            max_accel_mps2=specs[s.id].max_accel_mps2, radius_m=specs[s.id].radius_m,
        )
        for s in world.robot_states().values()
        if s.status == "running"
    ]
    movers = [
        MoverView(id=o.id, t_s=stamp_s, x=o.x, y=o.y, vx=o.vx, vy=o.vy, radius_m=o.radius)
        for o in world.obstacle_states()
    ]
    return robots, movers


def run_closed_loop(
    scenario: Scenario,
    config: WorkcellConfig,
    *,
    seed: int = 0,
    delay_s: float = 0.0,
    compensate: bool = True,
    heading_gain_per_s: float = DEFAULT_HEADING_GAIN_PER_S,
    max_time_s: float | None = None,
) -> LoopResult:
    """Run one scenario to completion with the workcell planner in the loop.

    Args:
        scenario: world scenario (SI).
        config: planner parameters.
        seed: world seed.
        delay_s: age of the truth the planner sees [s] (report latency).
        compensate: plan at t_effect = now (True) or at the stale stamp (False).
        heading_gain_per_s: agent heading gain [1/s]. The default 5 1/s (half of the
            dead-beat 1/dt at dt = 0.1 s) keeps the loop stable with 0.2 s report delay; the
            dead-beat gain reproduces the advised turn rate but zig-zags under delay.
        max_time_s: stop early after this sim time [s] (None: the scenario's duration).
    """
    dt = scenario.dt_s
    gain = heading_gain_per_s
    world = World(scenario, seed=seed)
    planner = WorkcellPlanner(config, dt)
    specs = {r.id: r for r in scenario.robots}
    held: dict[str, Decision] = {}
    history: deque = deque()
    triggers = dict.fromkeys(specs, 0)
    fallbacks = dict.fromkeys(specs, 0)
    while not world.done and (max_time_s is None or world.t < max_time_s - STAMP_TOL_S):
        now = world.t
        history.append((now, _views(world, scenario, now)))
        while len(history) > 1 and history[1][0] <= now - delay_s + STAMP_TOL_S:
            history.popleft()
        stamp, (robot_views, mover_views) = history[0]
        for d in planner.decide(robot_views, mover_views, now if compensate else stamp):
            triggers[d.robot_id] += d.triggered
            fallbacks[d.robot_id] += d.fallback
            if d.subgoal is not None:
                held[d.robot_id] = d
        commands = {}
        for rid, truth in world.robot_states().items():
            spec = specs[rid]
            d = held.get(rid)
            fresh = d is not None and now < d.valid_until_s - STAMP_TOL_S
            target = d.subgoal if fresh else spec.goal
            v, w = _heading_agent(
                truth, spec.goal, target, spec.max_speed_mps, spec.max_turn_rate_radps,
                d.advised_speed_mps if fresh else None, gain,
            )
            commands[rid] = Command(v, w, d.subgoal if fresh else None)
        world.step(commands)
    summary = world.summary()
    robots = {
        rid: RobotOutcome(
            s["outcome"], s["time_to_goal_s"], s["min_clearance_m"], s["interventions"],
            s["subgoal_episodes"], triggers[rid], fallbacks[rid],
        )
        for rid, s in summary["robots"].items()
    }
    return LoopResult(summary["outcome"], summary["sim_time_s"], robots)
