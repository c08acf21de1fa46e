"""Entry point of the world simulator process.

    python -m world_sim table1 --listen tcp/127.0.0.1:7447 --out runs/manual
"""

from __future__ import annotations

import argparse
import contextlib
import json
import logging
import threading
import time
from pathlib import Path
from typing import Any

from cell.scenario import Scenario, ScenarioError, load_scenario
from protocol.cli import (
    EXIT_COLLISION,
    EXIT_FAILED,
    EXIT_REACHED,
    EXIT_TIMEOUT,
    EXIT_USAGE,
    Parser,
    positive,
    seed,
    speed,
)
from protocol.runtime import TransportCounters, run_node
from protocol.session import (
    add_transport_args,
    install_stop_signals,
    make_config,
    open_session,
    setup_logging,
)
from world_sim.node import WorldNode, WorldNodeConfig
from world_sim.recorder import write_trajectory_csv
from world_sim.world import World

log = logging.getLogger("world_sim")
OUTCOME_EXIT = {"reached": EXIT_REACHED, "collision": EXIT_COLLISION, "timeout": EXIT_TIMEOUT}


def build_parser() -> argparse.ArgumentParser:
    p = Parser(prog="python -m world_sim", description="The simulated world (the truth).")
    p.add_argument("scenario", help="shipped scenario name or path to a scenario YAML")
    p.add_argument("--mode", choices=("lockstep", "realtime"), default="lockstep")
    p.add_argument("--speed", type=speed, default=1.0, help="real-time factor in realtime mode")
    p.add_argument("--seed", type=seed, default=None, help="sensor-noise seed (default: the scenario's)")
    p.add_argument("--no-workcell", action="store_true", help="run without a workcell (do not wait for it)")
    p.add_argument("--stall-timeout", type=positive, default=30.0, help="[s] lockstep wait before giving up")
    p.add_argument("--command-timeout", type=positive, default=WorldNodeConfig.command_timeout_s,
                   help="[s] real time: a robot whose commands stop this long is stopped (zero speed)")
    p.add_argument("--out", type=Path, help="write trajectory.csv and world.json here")
    p.add_argument("-v", "--verbose", action="store_true")
    add_transport_args(p)
    return p


def build_node(args: argparse.Namespace, scenario: Scenario | None = None) -> WorldNode:
    """The world node ``args`` describe (``scenario`` instead of loading ``args.scenario``).

    Raises:
        ScenarioError: The scenario does not load.
    """
    scenario = scenario or load_scenario(args.scenario)
    seed = scenario.seed if args.seed is None else args.seed
    config = WorldNodeConfig(cell=args.cell, mode=args.mode, speed=args.speed, workcell=not args.no_workcell,
                             stall_timeout_s=args.stall_timeout, command_timeout_s=args.command_timeout)
    return WorldNode(config, World(scenario, seed=seed))


def report(node: WorldNode, transport: TransportCounters, now: float, stopped: bool = False) -> dict[str, Any]:
    """What world.json holds: the node's counters, the transport's and the world's summary."""
    world = node.world
    return {**node.stats(now), **transport.as_dict(), "seed": world.seed, "scenario": world.scenario.name,
            "scenario_source": world.scenario.source, "world": world.summary(), "stopped": stopped}


def write_outputs(node: WorldNode, stats: dict[str, Any], out: Path, trajectory: bool = True) -> None:
    """world.json (and trajectory.csv unless it was streamed) into ``out``."""
    out.mkdir(parents=True, exist_ok=True)
    if trajectory:
        write_trajectory_csv(node.world.trajectory_rows(), out / "trajectory.csv")
    (out / "world.json").write_text(json.dumps(stats, indent=2, default=str))


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        node = build_node(args)
        conf = make_config(args)
    except (ScenarioError, ValueError) as exc:
        print(f"world_sim: {exc}")
        return EXIT_USAGE
    setup_logging("world_sim", args.verbose)
    world = node.world
    stop = threading.Event()
    install_stop_signals(stop)
    with contextlib.ExitStack() as files:
        if args.out is not None:  # written as the run goes: a killed world leaves the trajectory so far
            try:
                args.out.mkdir(parents=True, exist_ok=True)
                fh = files.enter_context(open(args.out / "trajectory.csv", "w", newline="", encoding="utf-8",
                                              buffering=1))
            except OSError as exc:
                print(f"world_sim: --out {args.out}: cannot write there ({exc.strerror})")
                return EXIT_USAGE
            world.stream_trajectory(fh)
        return _serve(args, node, conf, stop)


def _serve(args: argparse.Namespace, node: WorldNode, conf: Any, stop: threading.Event) -> int:
    world = node.world
    try:
        with open_session(conf, "world_sim") as session:
            log.info("world %s up (seed %d, %s), waiting for %d processes", world.scenario.name, world.seed,
                     args.mode, len(node.expected))
            transport = run_node(session, node, args.cell, stop)
    except ValueError as exc:
        log.error("%s", exc)
        return EXIT_FAILED
    if args.out is not None:
        write_outputs(node, report(node, transport, time.monotonic(), stop.is_set()), args.out, trajectory=False)
    if node.failure is not None or not node.done:
        log.error("run did not finish: %s", node.failure or "stopped")
        return EXIT_FAILED
    outcome = world.summary()["outcome"]
    log.info("outcome %s at t=%.1f s after %d ticks", outcome, world.t, world.tick)
    return OUTCOME_EXIT[outcome]
