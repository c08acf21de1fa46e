"""Run a scenario with the real node logic of all three processes in one process, no Zenoh.

The world, agent and workcell nodes are the same classes the processes run; here a FIFO queue
routes their outputs by key pattern instead of Zenoh. Lockstep only. Results match a lockstep
run through the processes (same seed and flags -> same trajectory), so this is the fast path for
tuning and for tests of the planners in closed loop.

    result = run_inprocess(load_scenario("table1"), planner="fuzzy", latency_ms=200, loss=0.1)
    result.summary["outcome"], result.world.trajectory_rows()
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass
from typing import Any

from cell.scenario import Scenario, scenario_bounds
from protocol.codec import decode, encode
from protocol.link import BurstLoss, LinkImpairment, derive_seed
from robot_agent.node import AgentConfig, AgentNode, RobotLimits
from robot_agent.planners import make_planner
from workcell_server.config import WorkcellConfig, load_workcell_config
from workcell_server.node import WorkcellNode, WorkcellNodeConfig, link_seed
from workcell_server.strategy import StrategyPlanner
from world_sim.node import WorldNode, WorldNodeConfig
from world_sim.world import World

MAX_EVENTS_PER_TICK = 10_000  # guards against a routing loop


def key_matches(pattern: str, key: str) -> bool:
    """Zenoh-style key matching for the patterns the nodes use ('*' = one chunk, '**' = any)."""
    p, k = pattern.split("/"), key.split("/")

    def match(i: int, j: int) -> bool:
        if i == len(p):
            return j == len(k)
        if p[i] == "**":
            return any(match(i + 1, jj) for jj in range(j, len(k) + 1))
        if j == len(k):
            return False
        return (p[i] == "*" or p[i] == k[j]) and match(i + 1, j + 1)

    return match(0, 0)


@dataclass
class InprocessResult:
    summary: dict[str, Any]
    world: World
    agents: dict[str, AgentNode]
    workcell: WorkcellNode | None


def run_inprocess(
    scenario: Scenario,
    planner: str = "fuzzy",
    workcell: bool = True,
    seed: int | None = None,
    latency_ms: float = 0.0,
    jitter_ms: float = 0.0,
    loss: float = 0.0,
    burst: BurstLoss | None = None,
    workcell_config: WorkcellConfig | None = None,
    workcell_strategy: str = "paper",
    cell: str = "cell1",
    wire: bool = True,
) -> InprocessResult:
    """Run to the end in lockstep; ``wire`` passes every message through the codec as on the bus.

    ``workcell_strategy`` is the workcell's decision rule: ``"paper"`` or ``"vo"``.
    """
    seed = scenario.seed if seed is None else seed
    world = World(scenario, seed=seed)
    wnode = WorldNode(WorldNodeConfig(cell=cell, workcell=workcell), world)
    bounds = scenario_bounds(scenario)
    agents: dict[str, AgentNode] = {}
    for r in scenario.robots:
        limits = RobotLimits.from_spec(r)
        down = LinkImpairment(latency_ms, jitter_ms, loss, burst, derive_seed(seed, "link"))
        agents[r.id] = AgentNode(AgentConfig(cell=cell, robot=limits, downlink=down, bounds=bounds),
                                 make_planner(planner, sonar_count=scenario.sonar.count))
    wc = None
    if workcell:
        up = LinkImpairment(latency_ms, jitter_ms, loss, burst, link_seed(seed))
        wc = WorkcellNode(WorkcellNodeConfig(cell=cell, uplink=up),
                          StrategyPlanner(workcell_config or load_workcell_config(), workcell_strategy))
    nodes: list[Any] = [wnode, *agents.values()] + ([wc] if wc is not None else [])
    routes = [(n, n.patterns()) for n in nodes]
    by_key: dict[str, list[Any]] = {}
    queue: deque[tuple[str, Any]] = deque()

    def post(outputs: list[tuple[str, Any]]) -> None:
        for key, msg in outputs:
            queue.append((key, decode(encode(msg)) if wire else msg))

    post(wnode.start(0.0))
    for r in scenario.robots:
        post(wnode.on_alive("agent", r.id, True, 0.0))
    if workcell:
        post(wnode.on_alive("workcell", "workcell", True, 0.0))
    events = 0
    while queue and not wnode.done:
        key, msg = queue.popleft()
        subscribers = by_key.get(key)
        if subscribers is None:  # the set of keys is small and fixed: match each once
            subscribers = by_key[key] = [n for n, pats in routes if any(key_matches(p, key) for p in pats)]
        for node in subscribers:
            post(node.on_message(key, msg, 0.0))
        events += 1
        if events > MAX_EVENTS_PER_TICK * (world.tick + 1):
            raise RuntimeError("in-process run is not making progress")
    if not wnode.done:
        raise RuntimeError(f"in-process run stalled at tick {world.tick}: waiting for {wnode._waiting_for()}")
    ws = world.summary()
    per = list(ws["robots"].values())
    summary = {
        "scenario": scenario.name, "seed": seed, "planner": planner, "workcell": workcell,
        "outcome": ws["outcome"], "sim_time_s": ws["sim_time_s"], "ticks": ws["ticks"],
        "time_to_goal_s": max(r["time_to_goal_s"] for r in per) if all(r["time_to_goal_s"] is not None for r in per)
        else None,
        "lower_bound_s": max(r["lower_bound_s"] for r in per),
        "min_clearance_m": min(r["min_clearance_m"] for r in per),
        "collisions": [dict(c, robot_id=rid) for rid, r in ws["robots"].items() for c in r["collisions"]],
        "interventions": sum(a.counters.subgoals_applied for a in agents.values()),
        "intervention_ticks": sum(r["interventions"] for r in per),
        "robots": ws["robots"],
    }
    t = summary["time_to_goal_s"]
    summary["time_ratio"] = t / summary["lower_bound_s"] if t is not None and summary["lower_bound_s"] else None
    if wc is not None:
        summary["workcell"] = wc.stats()
    return InprocessResult(summary, world, agents, wc)

