"""Entry point of the world simulator process.

    python -m world_sim table1 --listen tcp/127.0.0.1:7447 --out runs/manual
"""

from __future__ import annotations

import argparse
import json
import logging
import threading
import time
from pathlib import Path

from cell.scenario import ScenarioError, load_scenario
from protocol import keys
from protocol.cli import (
    EXIT_COLLISION,
    EXIT_FAILED,
    EXIT_REACHED,
    EXIT_TIMEOUT,
    EXIT_USAGE,
    positive,
)
from protocol.runtime import run_node
from protocol.session import (
    add_transport_args,
    install_stop_signals,
    make_config,
    open_session,
    setup_logging,
)
from world_sim.node import WorldNode, WorldNodeConfig
from world_sim.world import World, write_trajectory_csv

log = logging.getLogger("world_sim")
OUTCOME_EXIT = {"reached": EXIT_REACHED, "collision": EXIT_COLLISION, "timeout": EXIT_TIMEOUT}


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m world_sim", description="The simulated world (the truth).")
    p.add_argument("scenario", help="shipped scenario name or path to a scenario YAML")
    p.add_argument("--mode", choices=("lockstep", "realtime"), default="lockstep")
    p.add_argument("--speed", type=positive, default=1.0, help="real-time factor in realtime mode")
    p.add_argument("--seed", type=int, default=None, help="sensor-noise seed (default: the scenario's)")
    p.add_argument("--no-workcell", action="store_true", help="run without a workcell (do not wait for it)")
    p.add_argument("--stall-timeout", type=positive, default=30.0, help="[s] lockstep wait before giving up")
    p.add_argument("--out", type=Path, help="write trajectory.csv and world.json here")
    p.add_argument("-v", "--verbose", action="store_true")
    add_transport_args(p)
    return p


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        scenario = load_scenario(args.scenario)
        conf = make_config(args)
    except (ScenarioError, ValueError) as exc:
        print(f"world_sim: {exc}")
        return EXIT_USAGE
    setup_logging("world_sim", args.verbose)
    seed = scenario.seed if args.seed is None else args.seed
    world = World(scenario, seed=seed)
    node = WorldNode(WorldNodeConfig(cell=args.cell, mode=args.mode, speed=args.speed,
                                     workcell=not args.no_workcell, stall_timeout_s=args.stall_timeout), world)
    stop = threading.Event()
    install_stop_signals(stop)
    try:
        with open_session(conf, "world_sim") as session:
            log.info("world %s up (seed %d, %s), waiting for %d processes", scenario.name, seed, args.mode,
                     len(node.expected))
            transport = run_node(session, node, node.patterns(), stop, keys.alive_key(args.cell, "world", "world"),
                                 heartbeat=(keys.heartbeat_key(args.cell, "world", "world"), "world", "world"),
                                 alive_pattern=keys.alive_pattern(args.cell))
    except ValueError as exc:
        log.error("%s", exc)
        return EXIT_FAILED
    summary = world.summary()
    stats = {**node.stats(time.monotonic()), **transport, "seed": seed, "scenario": scenario.name,
             "scenario_source": scenario.source, "world": summary, "stopped": stop.is_set()}
    if args.out is not None:
        args.out.mkdir(parents=True, exist_ok=True)
        write_trajectory_csv(world.trajectory_rows(), args.out / "trajectory.csv")
        (args.out / "world.json").write_text(json.dumps(stats, indent=2, default=str))
    if node.failure is not None or not node.done:
        log.error("run did not finish: %s", node.failure or "stopped")
        return EXIT_FAILED
    log.info("outcome %s at t=%.1f s after %d ticks", summary["outcome"], world.t, world.tick)
    return OUTCOME_EXIT[summary["outcome"]]
