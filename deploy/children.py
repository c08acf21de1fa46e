"""What one run starts: the run's options, and each child's command line built with that child's
own parser (so a flag renamed in a process cannot silently drift from the harness).

Both drivers use the same plan: the harness starts ``python -m <module> <argv>`` for each child,
the in-process runner parses the same argv with the same parser and builds the same node.

    spec = RunSpec(scenario_arg="table1", latency_ms=200.0, loss=0.1)
    for child in child_plan(spec, load_scenario("table1"), "tcp/127.0.0.1:7447", Path("runs/t1")): ...
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from cell.scenario import Scenario
from protocol import keys
from protocol.cli import child_argv
from protocol.keys import Identity
from protocol.link import BurstLoss
from robot_agent import main as agent_main
from robot_agent.planners import DEFAULT_PLANNER
from workcell_server import main as workcell_main
from workcell_server.strategy import DEFAULT_STRATEGY
from world_sim import main as world_main


@dataclass(frozen=True)
class RunSpec:
    """One run: what ``deploy run`` is asked for (``seed`` None = the scenario's)."""

    scenario_arg: str  # what the children load: a shipped name or a path
    planner: str = DEFAULT_PLANNER  # the agents' planner
    workcell: bool = True  # run the workcell computer
    workcell_strategy: str = DEFAULT_STRATEGY
    horizon: int | None = None  # workcell search horizon [control periods]
    seed: int | None = None
    mode: str = "lockstep"
    speed: float = 1.0  # real-time factor (realtime mode)
    latency_ms: float = 0.0  # [ms] one-way link latency
    jitter_ms: float = 0.0  # [ms]
    loss: float = 0.0
    burst: BurstLoss | None = None
    cell: str = "cell1"

    def options(self, scenario: Scenario) -> dict[str, Any]:
        """The run's options as summary.json and recordings echo them."""
        return {"seed": self.seed if self.seed is not None else scenario.seed, "mode": self.mode,
                "planner": self.planner, "workcell": self.workcell,
                "workcell_strategy": self.workcell_strategy if self.workcell else None,
                "latency_ms": self.latency_ms, "jitter_ms": self.jitter_ms, "loss": self.loss,
                "horizon": self.horizon}


@dataclass(frozen=True)
class ChildSpec:
    """One child process of a run."""

    name: str  # process and log name, e.g. robot_agent.amr1
    module: str  # python -m <module>
    argv: list[str]
    identity: Identity  # its liveliness token says it is ready
    parser: argparse.ArgumentParser

    def args(self) -> argparse.Namespace:
        """The options the child parses from its command line."""
        return self.parser.parse_args(self.argv)


def child_plan(spec: RunSpec, scenario: Scenario, endpoint: str | None, out: Path | None) -> list[ChildSpec]:
    """Every child of the run: world_sim, one robot_agent per robot, workcell_server (if any)."""
    common: dict[str, Any] = {"mode": spec.mode, "cell": spec.cell, "out": out}
    if endpoint is not None:
        common.update(connect=[endpoint], zenoh_mode="client")
    link = {"latency_ms": spec.latency_ms, "jitter_ms": spec.jitter_ms, "loss": spec.loss, "burst": spec.burst}
    wp, ap, cp = world_main.build_parser(), agent_main.build_parser(), workcell_main.build_parser()
    plan = [ChildSpec("world_sim", "world_sim", child_argv(
        wp, scenario=spec.scenario_arg, seed=spec.seed, speed=spec.speed, no_workcell=not spec.workcell,
        **common), keys.WORLD, wp)]
    for r in scenario.robots:
        argv = child_argv(ap, scenario=spec.scenario_arg, robot=r.id, planner=spec.planner, seed=spec.seed,
                          **link, **common)
        plan.append(ChildSpec(f"robot_agent.{r.id}", "robot_agent", argv, keys.agent_identity(r.id), ap))
    if spec.workcell:
        seed = spec.seed if spec.seed is not None else scenario.seed
        argv = child_argv(cp, seed=seed, horizon=spec.horizon, strategy=spec.workcell_strategy, **link, **common)
        plan.append(ChildSpec("workcell_server", "workcell_server", argv, keys.WORKCELL, cp))
    return plan
