"""In-process closed loop: a ``world_sim.World`` driven by one :class:`FuzzyPlanner` per robot.

No middleware: every tick reads each robot's sonar and pose, asks the planner for a command
straight to the robot's goal (no workcell) and steps the world until it is done.

Example:
    summary, rows = run_closed_loop(load_scenario("u_trap"), seed=0)
    print(summary["robots"]["amr1"]["outcome"])
"""

from __future__ import annotations

from cell.scenario import Scenario
from robot_agent.fuzzy_planner import FuzzyPlanner
from world_sim.world import Command, World

__all__ = ["run_closed_loop"]


def run_closed_loop(
    scenario: Scenario, seed: int = 0, planner: FuzzyPlanner | None = None
) -> tuple[dict, list[dict]]:
    """Run a scenario to the end with the onboard planner only.

    Args:
        scenario: Scenario to run.
        seed: World (sonar noise) seed.
        planner: Planner to use (default: the shipped one for the scenario's sonar ring).

    Returns:
        ``World.summary()`` and ``World.trajectory_rows()``.
    """
    if planner is None:
        planner = FuzzyPlanner.from_package(scenario.sonar.count, scenario.sonar.beam_width_rad)
    world = World(scenario, seed=seed)
    specs = {r.id: r for r in scenario.robots}
    while not world.done:
        commands = {}
        for rid, st in world.robot_states().items():
            if st.status != "running":
                continue
            spec = specs[rid]
            out = planner.step(world.sonar(rid), (st.x, st.y, st.theta), spec.goal,
                               spec.max_speed_mps, spec.max_turn_rate_radps)
            commands[rid] = Command(out.v_mps, out.omega_radps)
        world.step(commands)
    return world.summary(), world.trajectory_rows()
