"""Run a scenario with all of a run's nodes in one process, on the in-process bus.

The same plan as the harness (:func:`deploy.children.child_plan`): each child's command line is
parsed by that child's own parser and its node is built by that child's own ``build_node``; the
nodes join a :class:`protocol.local.LocalBus`, which hosts them exactly as the Zenoh driver does
(same decoding, dispatch, liveliness readiness and timers), and the summary comes from the same
builder, fed the same process reports. Lockstep: the same scenario, seed and flags give the
trajectory and summary.json of a run through the processes. The fast path for tuning and for
closed-loop tests of the planners.

    result = run_inprocess(load_scenario("table1"), planner="fuzzy", latency_ms=200, loss=0.1)
    result.summary.outcome, result.world.trajectory_rows()
"""

from __future__ import annotations

import json
import os
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from cell.scenario import Scenario
from deploy.children import ChildSpec, RunSpec, child_plan
from deploy.summary import ProcessReports, RunSummary, build_summary
from protocol.link import BurstLoss
from protocol.local import LocalBus
from protocol.runtime import NodeHost
from robot_agent import main as agent_main
from robot_agent.node import AgentNode
from workcell_server import main as workcell_main
from workcell_server.node import WorkcellNode
from world_sim import main as world_main
from world_sim.world import World

EVENTS_PER_TICK_PER_NODE = 1_000  # bound on bus events (a routing-loop guard), far above a real tick's


@dataclass
class InprocessResult:
    summary: RunSummary
    world: World
    agents: dict[str, AgentNode]
    workcell: WorkcellNode | None


def run_inprocess(
    scenario: Scenario,
    planner: str = "fuzzy",
    workcell: bool = True,
    collision_monitor: bool = True,
    seed: int | None = None,
    latency_ms: float = 0.0,
    jitter_ms: float = 0.0,
    loss: float = 0.0,
    burst: BurstLoss | None = None,
    workcell_strategy: str = workcell_main.DEFAULT_STRATEGY,
    workcell_knows: str = workcell_main.DEFAULT_KNOWLEDGE,
    horizon: int | None = None,
    cell: str = "cell1",
) -> InprocessResult:
    """Run ``scenario`` to the end in lockstep (see the module docstring)."""
    spec = RunSpec(scenario_arg=scenario.name, planner=planner, collision_monitor=collision_monitor, workcell=workcell,
                   workcell_strategy=workcell_strategy, workcell_knows=workcell_knows, horizon=horizon,
                   seed=seed, latency_ms=latency_ms, jitter_ms=jitter_ms, loss=loss, burst=burst, cell=cell)
    return run_spec(spec, scenario)


def run_spec(spec: RunSpec, scenario: Scenario, out: Path | None = None) -> InprocessResult:
    """Run one :class:`RunSpec` in process; with ``out``, write what the processes would write.

    Raises:
        RuntimeError: The run did not finish (the world's failure, e.g. a lockstep stall).
    """
    if spec.mode != "lockstep":
        raise ValueError("the in-process runner runs lockstep only")
    t0 = time.monotonic()
    bus = LocalBus(spec.cell)
    joined = _join(bus, spec, scenario)
    by_module = {c.module: h for c, h in joined}
    world, workcell = by_module["world_sim"], by_module.get("workcell_server")
    agents = {h.node.config.robot.id: h for c, h in joined if c.module == "robot_agent"}
    ticks = round(scenario.duration_s / scenario.dt_s) + 2
    bus.run(until=lambda: False, max_events=EVENTS_PER_TICK_PER_NODE * ticks * len(bus.hosts))
    if world.node.failure is not None or not world.node.done:
        raise RuntimeError(f"in-process run failed: {world.node.failure or 'did not finish'}")
    reports = ProcessReports(
        world=_as_json(world_main.report(world.node, world.counters(), bus.clock())),
        agents={rid: _as_json(agent_main.report(h.node, h.counters())) for rid, h in agents.items()},
        workcell=None if workcell is None else _as_json(
            workcell_main.report(workcell.node, workcell.counters(), spec.workcell_strategy)))
    pid = os.getpid()
    world_exit = world_main.OUTCOME_EXIT[reports.world["world"]["outcome"]]  # the world's own report
    processes = [{"name": c.name, "pid": pid, "exit_code": world_exit if h is world else 0} for c, h in joined]
    options = spec.options(scenario)
    summary = build_summary(options, scenario, reports, processes, time.monotonic() - t0, None,
                            workcell_strategy=options["workcell_strategy"])
    if out is not None:
        world_main.write_outputs(world.node, reports.world or {}, out)
        summary.write(out / "summary.json")
    return InprocessResult(summary, world.node.world, {rid: h.node for rid, h in agents.items()},
                           None if workcell is None else workcell.node)


def _join(bus: LocalBus, spec: RunSpec, scenario: Scenario) -> list[tuple[ChildSpec, NodeHost]]:
    """Build every child's node from its own command line and join it to the bus."""
    joined = []
    for child in child_plan(spec, scenario, endpoint=None, out=None):
        args = child.args()
        if child.module == "world_sim":
            node: Any = world_main.build_node(args, scenario)
        elif child.module == "robot_agent":
            node = agent_main.build_node(args, scenario)
        else:
            node = workcell_main.build_node(args, scenario)
        joined.append((child, bus.join(node)))
    return joined


def _as_json(report: dict[str, Any]) -> dict[str, Any]:
    """A process report as it reads back from its file."""
    return json.loads(json.dumps(report, default=str))
