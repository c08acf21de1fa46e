"""Closed loop on the paper's Table I scenario (in-process World, no bus)."""

from __future__ import annotations

from pathlib import Path

import pytest

from deploy.tuning.workcell_loop import run_closed_loop
from workcell_server.config import load_workcell_config

world_scenario = pytest.importorskip("cell.scenario")

LOWER_BOUND_S = 23.0  # [s] 6.9 m at 0.3 m/s


def table1():
    """The shipped table1 scenario, loaded by path: under pytest's importlib mode the name
    ``world_sim`` can resolve to the tests/world_sim namespace, which breaks name lookup."""
    path = Path(world_scenario.__file__).with_name("scenarios") / "table1.yaml"
    return world_scenario.load_scenario(path)


@pytest.mark.parametrize(("delay_s", "compensate"), [(0.0, True), (0.2, True)])
def test_table1_reaches_goal_without_collision(delay_s: float, compensate: bool) -> None:
    result = run_closed_loop(
        table1(), load_workcell_config(), delay_s=delay_s,
        compensate=compensate,
    )
    amr = result.robots["amr1"]
    assert result.outcome == "reached" and amr.outcome == "reached"
    assert amr.min_clearance_m > 0.0
    assert amr.interventions >= 1 and amr.triggers >= 1
    assert amr.time_to_goal_s <= 1.15 * LOWER_BOUND_S


def test_without_planner_table1_collides() -> None:
    """The same agent with a threshold that never fires hits obs1: the planner is what helps."""
    cfg = load_workcell_config().model_copy(update={"c_threshold_s": 1e-6})
    result = run_closed_loop(table1(), cfg)
    assert result.outcome == "collision" and result.robots["amr1"].interventions == 0
