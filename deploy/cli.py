"""``python -m deploy``: the launch harness.

    python -m deploy run table1                      # the paper's Table I, all three processes
    python -m deploy run u_trap --no-workcell --planner fuzzy --out runs/u
    python -m deploy run table1 --workcell-strategy vo --record runs/vo.mcap   # VO baseline, recorded
    python -m deploy run shop_floor --animate --out runs/sf                   # + runs/sf/run.gif
    python -m deploy replay runs/vo.mcap --out runs/vo-replay                  # map.png from the recording
    python -m deploy sweep table1 --latency-ms 0,200 --loss 0,0.1 --seeds 3 --jobs 2 --out runs/sw
    python -m deploy report runs/sw                                            # runs/sw/report.md
"""

from __future__ import annotations

import argparse
import errno
import logging
import os
import sys
import threading
import time
from pathlib import Path

import yaml

from cell.routing import NoRouteError
from cell.scenario import (
    Scenario,
    ScenarioError,
    list_scenarios,
    load_scenario,
    scenario_to_yaml_dict,
    with_fleet,
)
from deploy.animate import animation_path, check_animation_path
from deploy.certs import add_certs_parser, cmd_certs
from deploy.children import add_run_args, spec_from_args
from deploy.harness import RunOptions, run
from deploy.oracle import add_oracle_parser, cmd_oracle
from deploy.report import add_report_parser, cmd_report
from deploy.summary import ProcessReports, build_summary, format_summary
from deploy.sweep import add_sweep_parser, cmd_sweep
from protocol.cli import EXIT_FAILED, EXIT_USAGE, Parser
from protocol.session import install_stop_signals
from workcell_server.routes import check_routes
from world_sim.recorder import read_trajectory

log = logging.getLogger("deploy")


def build_parser() -> argparse.ArgumentParser:
    p = Parser(prog="python -m deploy", description="Launch and run the shared-control system.")
    sub = p.add_subparsers(dest="command", required=True)
    add_run_args(sub.add_parser("run", help="run one scenario through world_sim, robot_agent(s) and workcell_server"))
    rp = sub.add_parser("replay", help="redraw map.png from an MCAP recording alone")
    rp.add_argument("recording", type=Path, help="FILE.mcap written by run/sweep --record")
    rp.add_argument("--out", type=Path, required=True, help="output folder for map.png and trajectory.csv")
    add_sweep_parser(sub)
    add_certs_parser(sub)
    add_report_parser(sub)
    add_oracle_parser(sub)
    return p


def _make_out(out: Path) -> None:
    """Create the run folder; OSError where it cannot be made or written."""
    out.mkdir(parents=True, exist_ok=True)
    if not os.access(out, os.W_OK):
        raise PermissionError(errno.EACCES, os.strerror(errno.EACCES))


def _cannot_write(out: Path, exc: OSError) -> int:
    print(f"deploy run: --out {out}: cannot write there ({exc.strerror})", file=sys.stderr)
    return EXIT_USAGE


def cmd_run(args: argparse.Namespace) -> int:
    try:
        scenario = load_scenario(args.scenario)
    except ScenarioError as exc:
        print(f"deploy: {exc}", file=sys.stderr)
        return EXIT_USAGE
    out = args.out or Path("runs") / f"{scenario.name}-{time.strftime('%Y%m%d-%H%M%S')}"
    scenario_arg = args.scenario if args.scenario in list_scenarios() else str(Path(args.scenario).resolve())
    if args.fleet is not None:  # the processes load the fleet's scenario from the run folder
        try:
            scenario = with_fleet(scenario, args.fleet)
            _make_out(out)
            path = out / "scenario.yaml"
            path.write_text(yaml.safe_dump(scenario_to_yaml_dict(scenario), sort_keys=False))
        except ScenarioError as exc:
            print(f"deploy: --fleet {args.fleet}: {exc}", file=sys.stderr)
            return EXIT_USAGE
        except OSError as exc:
            return _cannot_write(out, exc)
        scenario = load_scenario(path)
        scenario_arg = str(path.resolve())
    spec = spec_from_args(args, scenario_arg)
    if scenario.has_jobs and not spec.workcell:
        print(f"deploy: {scenario.name}: its transport jobs are dispatched by the workcell: "
              "it cannot run with --no-workcell", file=sys.stderr)
        return EXIT_USAGE
    animation = animation_path(args.animate, out)
    if animation is not None:
        try:
            check_animation_path(animation)  # before the run, not after it
        except ValueError as exc:
            print(f"deploy run: --animate {exc}", file=sys.stderr)
            return EXIT_USAGE
    try:
        check_routes(scenario)  # a goal no robot can reach is a bad scenario, whoever drives
    except NoRouteError as exc:
        print(f"deploy: {exc}", file=sys.stderr)
        return EXIT_USAGE
    try:  # the last check: a usage error above leaves no folder behind
        _make_out(out)
    except OSError as exc:
        return _cannot_write(out, exc)
    options = spec.options(scenario)
    opts = RunOptions(spec, scenario, out, quiet=args.quiet, record=args.record, record_metadata=options,
                      insecure=args.insecure)
    stop = threading.Event()
    install_stop_signals(stop)
    result = run(opts, stop)
    recording = None
    if result.recording is not None:
        recording = {k: result.recording[k] for k in ("path", "messages", "bad_messages")}
    summary = build_summary(options, scenario, ProcessReports.read(out, scenario), result.processes,
                            result.wall_time_s, result.failure, workcell_strategy=options["workcell_strategy"],
                            ready_s=result.ready_s, recording=recording)
    summary.write(out / "summary.json")
    if not args.no_map and (out / "trajectory.csv").exists():
        from deploy.plot import draw_map  # matplotlib: only when drawing

        draw_map(scenario, read_trajectory(out / "trajectory.csv"), out / "map.png",
                 collisions=[c.model_dump() for c in summary.collisions],
                 episodes=[e.model_dump() for e in summary.intervention_episodes or []],
                 routes=[r.model_dump() for r in summary.routes or []])
    if summary.production is not None and not args.no_map:
        from deploy.gantt import draw_gantt  # matplotlib: only when drawing

        draw_gantt([j.model_dump() for j in summary.production.jobs], [r.id for r in scenario.robots],
                   out / "gantt.png", title=f"{scenario.name}: transport jobs per robot")
    if animation is not None and (out / "trajectory.csv").exists():
        animation = _animate(scenario, out / "trajectory.csv", animation)
    print(format_summary(summary))
    print(results_line(out, drew_map=not args.no_map, animation=animation,
                       gantt=summary.production is not None and not args.no_map))
    if result.recording is not None:
        print(f"  recorded {result.recording['messages']} messages to {args.record} "
              f"(+ {result.recording.get('scene_updates', 0)} Foxglove scene updates on /scene)")
    if result.failure == "interrupted":
        return 130
    return result.exit_code if result.failure is None else EXIT_FAILED


def results_line(out: Path, drew_map: bool, animation: Path | None, gantt: bool = False) -> str:
    """The line that says where a run's files are; an animation outside ``out`` by its full path."""
    files = ["summary.json", "trajectory.csv", *(["map.png"] if drew_map else []), *(["gantt.png"] if gantt else [])]
    if animation is not None:
        files.append(animation.name if animation.parent == out else str(animation))
    return f"  results in {out}/ ({', '.join(files)}, logs/)"


def _animate(scenario: Scenario, trajectory: Path, path: Path) -> Path | None:
    """Write the run's animation; a failure is reported in one line (the run's result stands)."""
    from deploy.animate import animate_run  # matplotlib: only when drawing

    try:
        return animate_run(scenario, read_trajectory(trajectory), path)
    except (OSError, ValueError) as exc:
        print(f"deploy run: --animate: {exc}", file=sys.stderr)
        return None


def main(argv: list[str] | None = None) -> int:
    logging.basicConfig(level=logging.INFO, format="%(asctime)s deploy[%(process)d] %(levelname)s: %(message)s")
    args = build_parser().parse_args(argv)
    out = getattr(args, "out", None)
    if out is not None and out.exists() and not out.is_dir():
        print(f"deploy {args.command}: --out {out}: exists and is not a folder", file=sys.stderr)
        return EXIT_USAGE
    if getattr(args, "quiet", False):
        logging.getLogger().setLevel(logging.WARNING)
    if args.command == "run":
        return cmd_run(args)
    if args.command == "replay":
        return cmd_replay(args)
    if args.command == "sweep":
        return cmd_sweep(args)
    if args.command == "certs":
        return cmd_certs(args)
    if args.command == "report":
        return cmd_report(args)
    if args.command == "oracle":
        return cmd_oracle(args)
    return EXIT_USAGE


def cmd_replay(args: argparse.Namespace) -> int:
    from deploy.replay import replay  # matplotlib: only when drawing

    try:
        path = replay(args.recording, args.out)
    except (OSError, ValueError) as exc:
        print(f"deploy replay: {args.recording}: {exc}", file=sys.stderr)
        return EXIT_USAGE
    print(f"map redrawn from {args.recording} -> {path}")
    return 0
