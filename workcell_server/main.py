"""Entry point of the workcell server process.

    python -m workcell_server --connect tcp/127.0.0.1:7447 --latency-ms 200 --loss 0.1
"""

from __future__ import annotations

import argparse
import contextlib
import json
import logging
import math
import threading
from collections.abc import Callable
from pathlib import Path
from typing import Any

from pydantic import ValidationError

from cell.routing import Layout, NoRouteError
from cell.scenario import Scenario, load_scenario
from protocol.cli import EXIT_FAILED, EXIT_USAGE, Parser, add_link_args, link_from_args, seed
from protocol.errors import first_error
from protocol.runtime import TransportCounters, run_node
from protocol.session import (
    add_transport_args,
    install_stop_signals,
    make_config,
    open_session,
    setup_logging,
)
from workcell_server.config import WorkcellConfigError, load_workcell_config
from workcell_server.dispatch import Dispatcher, FleetRobot
from workcell_server.node import WorkcellNode, WorkcellNodeConfig, link_seed
from workcell_server.routes import RouteManager, check_routes
from workcell_server.spacetime import SpacetimeConfig
from workcell_server.strategy import DEFAULT_STRATEGY, STRATEGIES, StrategyPlanner
from workcell_server.vo import VOConfig

log = logging.getLogger("workcell_server")
Point = tuple[float, float]
KNOWLEDGE = ("tracks", "layout", "layout+routes")  # what the workcell knows of the cell
DEFAULT_KNOWLEDGE = "layout+routes"


def build_parser() -> argparse.ArgumentParser:
    p = Parser(prog="python -m workcell_server", description="The workcell computer.")
    p.add_argument("--mode", choices=("lockstep", "realtime"), default="lockstep")
    p.add_argument("--seed", type=seed, default=0, help="link seed (use the run's seed)")
    p.add_argument("--config", type=Path, help="workcell planner YAML (default: the shipped one)")
    p.add_argument("--horizon", type=int, help="control periods each candidate is evaluated over (1 = the paper)")
    p.add_argument("--c-threshold", type=float, help="collision-index threshold C_t [s]")
    p.add_argument("--strategy", choices=STRATEGIES, default=DEFAULT_STRATEGY,
                   help="decision rule: the paper's collision-index search or the velocity-obstacle baseline")
    p.add_argument("--vo-horizon", type=float, help="[s] velocity-obstacle time horizon (--strategy vo)")
    p.add_argument("--vo-margin", type=float, help="[m] velocity-obstacle radius margin (--strategy vo)")
    p.add_argument("--plan-from", choices=("next_tick", "arrival"), default="next_tick",
                   help="where a space-time plan starts: at the next tick (read by the robot at its own time) or "
                        "at its expected arrival over the link (--strategy spacetime)")
    p.add_argument("--monitor-only", action="store_true", help="compute collision indices, send no subgoals")
    p.add_argument("--workcell-knows", choices=KNOWLEDGE, default=DEFAULT_KNOWLEDGE,
                   help="tracks: vehicle tracks only (the paper); layout: + the cell layout (routes the robots "
                        "through the aisles, guards against stalls); layout+routes: + the known vehicles' routes")
    p.add_argument("--cell-file", help="the cell: a scenario YAML (shipped name or path) with walls, machines "
                                       "and stations; needed unless --workcell-knows tracks")
    p.add_argument("--out", type=Path, help="write workcell.json (indices, interventions, link) here on exit")
    p.add_argument("-v", "--verbose", action="store_true")
    add_link_args(p)
    add_transport_args(p)
    return p


def build_routes(args: argparse.Namespace, cell: Scenario | None, known: dict | None = None) -> RouteManager | None:
    """The route guard when the workcell knows the layout (None with ``tracks`` or no cell);
    every robot of the cell file must have a route to its goal. With the ``known`` vehicles'
    routes, routes keep clear of where those on one-way routes end up parked, where they can.

    Raises:
        NoRouteError: A robot has no route (the message names the robot and the goal).
    """
    if args.workcell_knows == "tracks" or cell is None:
        return None
    layout = Layout.from_scenario(cell)
    vehicles = list((known or {}).values())
    routes = RouteManager.knowing(layout, vehicles)
    check_routes(cell, routes.layout, routes.config.margin_m)  # a goal nobody can reach: an error now
    return routes


def build_node(args: argparse.Namespace, cell: Scenario | None = None) -> WorkcellNode:
    """The workcell node ``args`` describe (``cell`` instead of loading ``args.cell_file``).

    Raises:
        WorkcellConfigError: The planner file or a flag that overrides it is invalid.
        ValueError: A VO flag is out of range, the cell file does not load (ScenarioError) or a
            robot of it has no route (NoRouteError).
    """
    config = load_workcell_config(args.config)
    updates = {}
    if args.horizon is not None:
        updates["horizon"] = args.horizon
    if args.c_threshold is not None:
        updates["c_threshold_s"] = args.c_threshold
    if updates:
        config = type(config).model_validate({**config.model_dump(), **updates})
    vo_updates = {k: v for k, v in (("time_horizon_s", args.vo_horizon), ("margin_m", args.vo_margin))
                  if v is not None}
    try:
        vo_config = VOConfig.model_validate(vo_updates)
    except ValidationError as exc:
        where, problem = first_error(exc)
        flag = {"time_horizon_s": "--vo-horizon", "margin_m": "--vo-margin"}[where]
        raise ValueError(f"{flag}: {problem}") from None
    if args.workcell_knows != "tracks" and cell is None:
        if not args.cell_file:
            raise ValueError(f"--workcell-knows {args.workcell_knows} needs --cell-file (or --workcell-knows tracks)")
        cell = load_scenario(args.cell_file)
    node_conf = WorkcellNodeConfig(cell=args.cell, mode=args.mode, uplink=link_from_args(args, link_seed(args.seed)),
                                   dt_s=cell.dt_s if cell is not None else None)
    known = {o.id: o for o in cell.obstacles if o.route_known} if cell and args.workcell_knows == "layout+routes" else {}
    routes = build_routes(args, cell, known)
    # a robot at its goal is done, unless it docks there and goes on (production jobs)
    arrival_m = cell.goal_tolerance_m if cell is not None and not cell.has_jobs else None
    planner = None if args.monitor_only else StrategyPlanner(
        config, args.strategy, vo_config, routes, known, spacetime=SpacetimeConfig(plan_from=args.plan_from),
        arrival_m=arrival_m)
    dispatcher = Dispatcher(cell, travel_s=route_travel(routes)) if cell is not None and cell.has_jobs else None
    return WorkcellNode(node_conf, planner, routes=routes, known_routes=known, dispatcher=dispatcher)


def route_travel(routes: RouteManager | None) -> Callable[[Point, Point, FleetRobot], float]:
    """Travel time [s] for the dispatcher's bids: route length through the layout (the straight
    line without one, or where there is no route) over top speed; memoized on 1 cm."""
    memo: dict[tuple, float] = {}

    def travel(a: Point, b: Point, robot: FleetRobot) -> float:
        key = (round(a[0], 2), round(a[1], 2), round(b[0], 2), round(b[1], 2), robot.radius_m)
        if key not in memo:
            length = math.dist(a, b)
            if routes is not None:
                with contextlib.suppress(NoRouteError):
                    length = routes.route_from(a, b, robot.radius_m).length_m
            memo[key] = length
        return memo[key] / robot.max_speed_mps

    return travel


def report(node: WorkcellNode, transport: TransportCounters, strategy: str) -> dict[str, Any]:
    """What workcell.json holds: indices, interventions, episodes, the uplink."""
    return {**node.stats(), **transport.as_dict(), "strategy": strategy}


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    setup_logging("workcell_server", args.verbose)
    try:
        node = build_node(args)
        conf = make_config(args)
    except (WorkcellConfigError, ValueError) as exc:
        print(f"workcell_server: {str(exc).splitlines()[0]}")
        return EXIT_USAGE
    stop = threading.Event()
    install_stop_signals(stop)
    try:
        with open_session(conf, "workcell_server") as session:
            log.info("workcell up (%s, coordination %s, strategy %s)", args.mode,
                     "off" if args.monitor_only else "on", args.strategy)
            transport = run_node(session, node, args.cell, stop)
    except ValueError as exc:
        log.error("%s", exc)
        return EXIT_FAILED
    stats = report(node, transport, args.strategy)
    log.info("done after %d ticks; subgoals sent %s", stats["ticks"], stats["subgoals_sent"])
    if args.out is not None:
        args.out.mkdir(parents=True, exist_ok=True)
        (args.out / "workcell.json").write_text(json.dumps(stats, indent=2))
    return 0
