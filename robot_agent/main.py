"""Entry point of the robot agent process.

    python -m robot_agent table1 --robot amr1 --connect tcp/127.0.0.1:7447 --planner fuzzy
"""

from __future__ import annotations

import argparse
import json
import logging
import math
import threading
from pathlib import Path
from typing import Any

from cell.scenario import Scenario, load_scenario, scenario_bounds
from protocol import keys
from protocol.cli import (
    EXIT_FAILED,
    EXIT_USAGE,
    Parser,
    add_link_args,
    link_from_args,
    name,
    positive,
    seed,
)
from protocol.link import derive_seed
from protocol.runtime import TransportCounters, run_node
from protocol.session import (
    add_transport_args,
    install_stop_signals,
    make_config,
    open_session,
    setup_logging,
)
from robot_agent.collision_monitor import MonitorConfig
from robot_agent.node import AgentConfig, AgentNode, RobotLimits
from robot_agent.planners import DEFAULT_PLANNER, PLANNERS, make_planner

log = logging.getLogger("robot_agent")


def build_parser() -> argparse.ArgumentParser:
    p = Parser(prog="python -m robot_agent", description="Onboard computer of one AMR.")
    p.add_argument("scenario", help="shipped scenario name or path to a scenario YAML")
    p.add_argument("--robot", type=name, help="robot id in the scenario (default: the first robot)")
    p.add_argument("--planner", choices=PLANNERS, default=DEFAULT_PLANNER)
    p.add_argument("--mode", choices=("lockstep", "realtime"), default="lockstep")
    p.add_argument("--seed", type=seed, default=None, help="link seed (default: the scenario's seed)")
    p.add_argument("--workcell-id", default=keys.WORKCELL.name, help="sender id whose subgoals are accepted")
    p.add_argument("--no-collision-monitor", action="store_true",
                   help="turn off the onboard sonar collision monitor (slows or stops the planner's command)")
    p.add_argument("--time-before-collision", type=positive, default=None, metavar="S",
                   help=f"collision monitor: keep first contact this far ahead [s] "
                        f"(default {MonitorConfig().time_before_collision_s:g})")
    p.add_argument("--out", type=Path, help="write agent-<id>.json (link and subgoal counters) here on exit")
    p.add_argument("-v", "--verbose", action="store_true")
    add_link_args(p)
    add_transport_args(p)
    return p


class UsageError(ValueError):
    """Options that name something the scenario does not have."""


def build_node(args: argparse.Namespace, scenario: Scenario | None = None) -> AgentNode:
    """The agent node ``args`` describe (``scenario`` instead of loading ``args.scenario``).

    Raises:
        ScenarioError: The scenario does not load.
        ValueError: An option names a robot the scenario lacks, or the planner cannot load.
    """
    scenario = scenario or load_scenario(args.scenario)
    robots = {r.id: r for r in scenario.robots}
    robot_id = args.robot or scenario.robots[0].id
    if robot_id not in robots:
        raise UsageError(f"--robot {robot_id!r}: not in scenario {scenario.name} (robots: {', '.join(robots)})")
    planner = make_planner(args.planner, sonar_count=scenario.sonar.count)
    seed = scenario.seed if args.seed is None else args.seed
    config = AgentConfig(cell=args.cell, robot=RobotLimits.from_spec(robots[robot_id]), mode=args.mode,
                         downlink=link_from_args(args, derive_seed(seed, "link")),
                         workcell_id=args.workcell_id, bounds=scenario_bounds(scenario),
                         sonar_count=scenario.sonar.count, sonar_max_range_m=scenario.sonar.max_range_m,
                         sonar_min_range_m=scenario.sonar.min_range_m,
                         collision_monitor=monitor_config(args), production=scenario.has_jobs,
                         goal_tolerance_m=scenario.goal_tolerance_m, dt_s=scenario.dt_s)
    return AgentNode(config, planner)


def monitor_config(args: argparse.Namespace) -> MonitorConfig | None:
    """The collision monitor's parameters the flags ask for (None: off)."""
    if args.no_collision_monitor:
        return None
    if args.time_before_collision is None:
        return MonitorConfig()
    return MonitorConfig(time_before_collision_s=args.time_before_collision)


def report(node: AgentNode, transport: TransportCounters) -> dict[str, Any]:
    """What agent-<id>.json holds: link and subgoal counters."""
    return {**node.stats(), **transport.as_dict()}


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        node = build_node(args)
        conf = make_config(args)
    except ValueError as exc:  # ScenarioError is one
        print(f"robot_agent: {exc}")
        return EXIT_USAGE
    robot_id = node.config.robot.id
    setup_logging(f"robot_agent.{robot_id}", args.verbose)
    stop = threading.Event()
    install_stop_signals(stop)
    try:
        with open_session(conf, "robot_agent") as session:
            log.info("robot %s up (planner %s, %s)", robot_id, node.planner.name, args.mode)
            transport = run_node(session, node, args.cell, stop)
    except ValueError as exc:
        log.error("%s", exc)
        return EXIT_FAILED
    stats = report(node, transport)
    log.info("done after %d ticks; subgoals applied on %d ticks, stale %d, invalid %d",
             stats["ticks"], stats["subgoals_applied_ticks"], stats["subgoals_stale"], stats["subgoals_invalid"])
    if args.out is not None:
        args.out.mkdir(parents=True, exist_ok=True)
        (args.out / f"agent-{robot_id}.json").write_text(json.dumps(stats, indent=2, default=_json_default))
    return 0


def _json_default(obj: object) -> object:
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    raise TypeError(type(obj).__name__)
