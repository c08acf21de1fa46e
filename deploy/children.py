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

from cell.scenario import Scenario, list_scenarios
from protocol import keys
from protocol.cli import Parser, add_link_args, child_argv, name, seed, speed
from protocol.keys import Identity
from protocol.link import BurstLoss
from robot_agent import main as agent_main
from robot_agent.planners import DEFAULT_PLANNER, PLANNERS
from workcell_server import main as workcell_main
from workcell_server.strategy import DEFAULT_STRATEGY, STRATEGIES
from world_sim import main as world_main


@dataclass(frozen=True)
class RunSpec:
    """One run: what ``deploy run`` is asked for (``seed`` None = the scenario's)."""

    scenario_arg: str  # what the children load: a shipped name or a path
    planner: str = DEFAULT_PLANNER  # the agents' planner
    collision_monitor: bool = True  # the agents' onboard sonar collision monitor
    workcell: bool = True  # run the workcell computer
    workcell_strategy: str = DEFAULT_STRATEGY
    workcell_knows: str = workcell_main.DEFAULT_KNOWLEDGE  # tracks | layout | layout+routes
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
                "planner": self.planner, "collision_monitor": self.collision_monitor, "workcell": self.workcell,
                "workcell_strategy": self.workcell_strategy if self.workcell else None,
                "workcell_knows": self.workcell_knows if self.workcell else None,
                "latency_ms": self.latency_ms, "jitter_ms": self.jitter_ms, "loss": self.loss,
                "horizon": self.horizon}


def positive_int(text: str) -> int:
    """An argparse type: an integer >= 1."""
    return _horizon(text)


def _horizon(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be >= 1, got {text!r}")
    return value


def add_run_args(p: argparse.ArgumentParser) -> argparse.ArgumentParser:
    """The flags of ``deploy run`` (the sweep starts each run with them, see :func:`run_parser`)."""
    p.add_argument("scenario", help=f"shipped scenario ({', '.join(list_scenarios())}) or a YAML path")
    p.add_argument("--mode", choices=("lockstep", "realtime"), default="lockstep")
    p.add_argument("--speed", type=speed, default=1.0, help="real-time factor (realtime mode)")
    p.add_argument("--planner", choices=PLANNERS, default=DEFAULT_PLANNER)
    p.add_argument("--no-collision-monitor", action="store_true",
                   help="run the agents without their onboard sonar collision monitor")
    p.add_argument("--no-workcell", action="store_true", help="run without the workcell computer")
    p.add_argument("--horizon", type=_horizon, default=None, help="workcell search horizon in control periods")
    p.add_argument("--workcell-strategy", choices=STRATEGIES, default=DEFAULT_STRATEGY,
                   help="workcell decision rule: the paper's search or the velocity-obstacle baseline")
    p.add_argument("--workcell-knows", choices=workcell_main.KNOWLEDGE, default=workcell_main.DEFAULT_KNOWLEDGE,
                   help="what the workcell knows: vehicle tracks only (the paper), + the layout (routes the robot "
                        "through the aisles), + the known vehicles' routes (default)")
    p.add_argument("--insecure", action="store_true",
                   help="plain TCP on loopback: no certificates, no access control (default: mutual TLS + ACL)")
    p.add_argument("--record", type=Path, default=None, metavar="FILE.mcap",
                   help="record every bus message (JSON, sim-time stamps) into an MCAP file")
    p.add_argument("--seed", type=seed, default=None, help="run seed (default: the scenario's)")
    p.add_argument("--out", type=Path, default=None, help="output folder (default runs/<scenario>-<time>)")
    p.add_argument("--cell", type=name, default="cell1", help="workcell name used in every key")
    p.add_argument("--fleet", type=positive_int, default=None, metavar="N",
                   help="run with N robots: the scenario's first N, or more of its first robot's kind at its free "
                        "depot stations (written to <out>/scenario.yaml, which every process loads)")
    p.add_argument("--no-map", action="store_true", help="skip drawing map.png")
    p.add_argument("--animate", nargs="?", const="", default=None, metavar="PATH",
                   help="write an animation of the run: <out>/run.gif, or PATH (.gif, or .mp4 with ffmpeg)")
    p.add_argument("-q", "--quiet", action="store_true", help="print only the summary")
    add_link_args(p)
    return p


def run_parser() -> argparse.ArgumentParser:
    """A parser of ``python -m deploy run`` alone."""
    return add_run_args(Parser(prog="python -m deploy run"))


def spec_from_args(args: argparse.Namespace, scenario_arg: str) -> RunSpec:
    """The run ``deploy run`` flags ask for."""
    return RunSpec(scenario_arg=scenario_arg, planner=args.planner, collision_monitor=not args.no_collision_monitor,
                   workcell=not args.no_workcell,
                   workcell_strategy=args.workcell_strategy, workcell_knows=args.workcell_knows,
                   horizon=args.horizon, seed=args.seed, mode=args.mode,
                   speed=args.speed, latency_ms=args.latency_ms, jitter_ms=args.jitter_ms, loss=args.loss,
                   burst=args.burst, cell=args.cell)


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


def child_plan(spec: RunSpec, scenario: Scenario, endpoint: str | None, out: Path | None,
               configs: dict[str, Path] | None = None) -> list[ChildSpec]:
    """Every child of the run: world_sim, one robot_agent per robot, workcell_server (if any);
    ``configs`` (identity -> Zenoh config, deploy.certs) gives each its certificate."""
    common: dict[str, Any] = {"mode": spec.mode, "cell": spec.cell, "out": out}
    if endpoint is not None:
        common.update(connect=[endpoint], zenoh_mode="client")
    configs = configs or {}

    def conf(ident: Identity) -> dict[str, Any]:
        return {"zenoh_config": str(configs[ident.name])} if ident.name in configs else {}

    link = {"latency_ms": spec.latency_ms, "jitter_ms": spec.jitter_ms, "loss": spec.loss, "burst": spec.burst}
    wp, ap, cp = world_main.build_parser(), agent_main.build_parser(), workcell_main.build_parser()
    plan = [ChildSpec("world_sim", "world_sim", child_argv(
        wp, scenario=spec.scenario_arg, seed=spec.seed, speed=spec.speed, no_workcell=not spec.workcell,
        **common, **conf(keys.WORLD)), keys.WORLD, wp)]
    for r in scenario.robots:
        argv = child_argv(ap, scenario=spec.scenario_arg, robot=r.id, planner=spec.planner, seed=spec.seed,
                          no_collision_monitor=not spec.collision_monitor, **link, **common,
                          **conf(keys.agent_identity(r.id)))
        plan.append(ChildSpec(f"robot_agent.{r.id}", "robot_agent", argv, keys.agent_identity(r.id), ap))
    if spec.workcell:
        seed = spec.seed if spec.seed is not None else scenario.seed
        argv = child_argv(cp, seed=seed, horizon=spec.horizon, strategy=spec.workcell_strategy,
                          workcell_knows=spec.workcell_knows, cell_file=spec.scenario_arg, **link, **common,
                          **conf(keys.WORKCELL))
        plan.append(ChildSpec("workcell_server", "workcell_server", argv, keys.WORKCELL, cp))
    return plan
