"""``python -m deploy sweep``: every combination of scenario x planner x latency x loss x seed, each
one a real ``python -m deploy run`` (all processes over Zenoh, lockstep) in ``DIR/runs/<run-id>``.

Resumable: a run whose ``summary.json`` exists is skipped (an interrupted one is redone, and
``--retry-failed`` redoes failed ones). A run that fails keeps a row with outcome ``failed``.
Planner variants (``--planners``): ``direct`` and ``fuzzy`` are the agent alone (no workcell, so
the link carries nothing and they run once per scenario and seed, with empty latency/loss);
``fuzzy+workcell`` is the paper (the workcell's collision-index search); ``fuzzy+vo`` has the
velocity-obstacle baseline in the workcell; ``fuzzy+spacetime`` the space-time planner
(workcell_server.spacetime). ``direct+workcell``, ``direct+vo`` and ``direct+spacetime`` work too.
At the end all runs in DIR go into ``DIR/results.csv`` (parameters and every summary.json field,
flattened with dots; deploy.results) and the plots are drawn (deploy.sweep_plots). The plan is made
by deploy.jobs and each run started and watched by deploy.runner, ``--jobs`` at a time on this
machine or, with ``--cluster``, on the workers of a Dask cluster (deploy.cluster).

    python -m deploy sweep table1 --latency-ms 0,100,200,400,800 --loss 0,0.1,0.3 --seeds 3 --jobs 2 --out runs/t1
    python -m deploy sweep random-200 --planners direct,fuzzy,fuzzy+workcell,fuzzy+vo --jobs 2 --out runs/r200
    python -m deploy sweep table1 --seeds 4 --planners fuzzy --cluster local:2 --out runs/t1c
"""

from __future__ import annotations

import argparse
import contextlib
import functools
import os
import signal
import sys
from collections import Counter
from collections.abc import Callable, Iterable, Sequence
from concurrent.futures import ThreadPoolExecutor, as_completed
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from tqdm import tqdm

from cell.scenario import ScenarioError, list_scenarios
from deploy.cluster import (
    ClusterSpec,
    RunnerSpec,
    open_cluster,
    parse_cluster,
    require_distributed,
    run_on_cluster,
)
from deploy.jobs import (
    Job,
    Variant,
    parse_floats,
    parse_variant,
    plan_jobs,
    resolve_targets,
    run_state,
)
from deploy.results import collect_rows, write_results
from deploy.runner import JobRunner
from deploy.sweep_plots import write_plots
from protocol.cli import EXIT_USAGE

MAX_JOBS = 8
FLEET_PLOT = "production.png"


@dataclass
class SweepResult:
    """What one call of ``sweep`` did."""

    planned: int  # runs in the plan
    skipped: int  # of them, already done in the sweep folder
    outcomes: Counter  # outcome -> runs this time
    results_csv: Path
    plots: list[Path]
    interrupted: bool = False  # Ctrl-C or SIGTERM ended it early


def sweep(target: str, out: Path, variants: Sequence[Variant], latencies: Sequence[float], losses: Sequence[float],
          seeds: int, jobs: int = 1, record: str | None = None, maps: bool = False, retry_failed: bool = False,
          progress: bool = True, cluster: ClusterSpec | None = None,
          fleets: Sequence[int | None] = (None,)) -> SweepResult:
    """Run the sweep (see the module docstring), on ``cluster`` if given (then ``jobs`` is not used).

    Raises:
        ScenarioError, ValueError: bad input; deploy.cluster.ClusterError (a ValueError): a cluster
            that cannot be reached or whose workers do not see ``out``.
    """
    if cluster is not None:
        out = out.absolute()  # the workers' runs write into it: the same path on every machine
    out.mkdir(parents=True, exist_ok=True)
    targets = resolve_targets(target, out)
    planned = plan_jobs(targets, variants, latencies, losses, range(seeds), fleets)
    todo = [j for j in planned if run_state(out / "runs" / j.run_id, retry_failed) == "todo"]
    bar = functools.partial(tqdm, total=len(todo), desc=f"sweep {target}", unit="run", file=sys.stderr,
                            disable=not progress, dynamic_ncols=True)
    if cluster is None:
        outcomes, interrupted = _run_all(JobRunner(out / "runs", record, maps), todo, jobs, bar())
    else:
        outcomes, interrupted = _run_on_cluster(cluster, out, RunnerSpec(str(out / "runs"), record, maps), todo, bar)
    rows = collect_rows(out)
    results = write_results(rows, out / "results.csv")

    plots = write_plots(rows, out)
    if any(r.get("production.total") for r in rows):  # transport jobs: throughput and lateness
        from deploy.fleet_plot import write_fleet_plot  # matplotlib: only when drawing

        plots.append(write_fleet_plot(rows, out / FLEET_PLOT))
    return SweepResult(len(planned), len(planned) - len(todo), outcomes, results, plots, interrupted)


def _run_all(runner: JobRunner, todo: Sequence[Job], jobs: int, bar: tqdm) -> tuple[Counter[str], bool]:
    """Run ``todo``, ``jobs`` at a time; (outcome counts, whether Ctrl-C/SIGTERM ended it early)."""
    pool = ThreadPoolExecutor(max_workers=max(1, jobs))
    try:
        futures = [pool.submit(runner.run, j) for j in todo]
        return _tally((fut.result() for fut in as_completed(futures)), bar, on_interrupt=runner.stop)
    finally:
        pool.shutdown(wait=True, cancel_futures=True)
        bar.close()


def _run_on_cluster(cluster: ClusterSpec, out: Path, runner: RunnerSpec, todo: Sequence[Job],
                    make_bar: Callable[[], tqdm]) -> tuple[Counter[str], bool]:
    """Run ``todo`` on the cluster (none: no connection), the progress bar shown once it is up;
    like ``_run_all``."""
    if not todo:
        return Counter(), False
    try:
        with open_cluster(cluster, out) as client, make_bar() as bar, \
                contextlib.closing(run_on_cluster(client, runner, todo)) as runs:
            return _tally(runs, bar)  # closing the runs stops them, if Ctrl-C came between two
    except KeyboardInterrupt:  # while the cluster started or closed
        return Counter(), True


def _tally(outcomes: Iterable[str], bar: tqdm, on_interrupt: Callable[[], None] = lambda: None
           ) -> tuple[Counter[str], bool]:
    """Count ``outcomes`` as they come, on the progress bar; (counts, whether Ctrl-C/SIGTERM ended it)."""
    counts: Counter[str] = Counter()
    try:
        for outcome in outcomes:
            counts[outcome] += 1
            bar.update(1)
            bar.set_postfix({k: v for k, v in sorted(counts.items())}, refresh=False)
    except KeyboardInterrupt:
        on_interrupt()
        return counts, True
    return counts, False


def add_sweep_parser(sub: Any) -> None:
    """Add the ``sweep`` subcommand to an argparse subparsers object."""
    s = sub.add_parser("sweep", help="run every scenario x planner x latency x loss x seed combination")
    s.add_argument("target", help=f"shipped scenario ({', '.join(list_scenarios())}), a YAML path, a comma list "
                                  "of them, or a suite random-N, fms-N or fms-static-N")
    s.add_argument("--latency-ms", default="0", help="comma-separated one-way latencies [ms] (default 0)")
    s.add_argument("--loss", default="0", help="comma-separated loss probabilities (default 0)")
    s.add_argument("--seeds", type=int, default=1, help="seeds 0..N-1 per combination (default 1)")
    s.add_argument("--planners", "--planner", dest="planners", default="fuzzy+workcell",
                   help="comma-separated variants: direct, fuzzy, fuzzy+workcell (the paper), fuzzy+vo, "
                        "fuzzy+spacetime")
    s.add_argument("--jobs", type=int, default=None,
                   help=f"runs in parallel on this machine (1..{MAX_JOBS}, default 1; each run is 3+ processes)")
    s.add_argument("--cluster", metavar="local:N|ADDRESS", default=None,
                   help="run on a Dask cluster instead of --jobs (not both): local:N starts N single-threaded "
                        "workers here; ADDRESS (tcp://HOST:8786) is a running scheduler, one run per worker "
                        "thread, and its workers must see --out at the same path (a shared filesystem)")
    s.add_argument("--out", type=Path, required=True, help="sweep folder (runs/, results.csv, plots)")
    s.add_argument("--record", nargs="?", const="bus.mcap", default=None, metavar="NAME.mcap",
                   help="record each run's bus into runs/<run-id>/NAME.mcap (default name bus.mcap)")
    s.add_argument("--fleet", default=None, metavar="N,M,...",
                   help="comma-separated fleet sizes (deploy run --fleet); with transport jobs the sweep also "
                        "draws production.png: throughput and lateness against fleet size and link")
    s.add_argument("--maps", action="store_true", help="draw map.png for every run")
    s.add_argument("--retry-failed", action="store_true", help="redo runs whose outcome is failed")


def _interrupt(signum: int, frame: Any) -> None:
    raise KeyboardInterrupt


def cmd_sweep(args: argparse.Namespace) -> int:
    """Run ``deploy sweep``; SIGTERM ends it like Ctrl-C. Exit code 0, EXIT_USAGE, or 130 if interrupted."""
    previous = signal.signal(signal.SIGTERM, _interrupt)  # end the running runs cleanly, like Ctrl-C
    try:
        return _cmd_sweep(args)
    finally:
        signal.signal(signal.SIGTERM, previous)


def _cmd_sweep(args: argparse.Namespace) -> int:
    try:
        variants = [parse_variant(v.strip()) for v in args.planners.split(",") if v.strip()]
        latencies = parse_floats(args.latency_ms, "--latency-ms")
        losses = parse_floats(args.loss, "--loss")
        if any(p > 1 for p in losses):
            raise ValueError(f"--loss: probabilities must be <= 1, got {args.loss!r}")
        jobs = 1 if args.jobs is None else args.jobs
        if args.seeds < 1 or not 1 <= jobs <= MAX_JOBS:
            raise ValueError(f"--seeds must be >= 1 and --jobs in 1..{MAX_JOBS}")
        if not variants:
            raise ValueError("--planners: name at least one variant")
        fleets: list[int | None] = [None]
        if args.fleet is not None:
            sizes = parse_floats(args.fleet, "--fleet")
            if any(n < 1 or n != int(n) for n in sizes):
                raise ValueError(f"--fleet: expected whole numbers >= 1, got {args.fleet!r}")
            fleets = [int(n) for n in dict.fromkeys(sizes)]
        cluster = None
        if args.cluster is not None:
            if args.jobs is not None:
                raise ValueError("--jobs and --cluster: give one (on a cluster, each worker thread runs one run)")
            cluster = parse_cluster(args.cluster)
            require_distributed()
        result = sweep(args.target, args.out, variants, latencies, losses, args.seeds, jobs, args.record,
                       args.maps, args.retry_failed, progress=not os.environ.get("DEPLOY_NO_PROGRESS"),
                       cluster=cluster, fleets=fleets)
    except (ScenarioError, ValueError) as exc:
        print(f"deploy sweep: {exc}", file=sys.stderr)
        return EXIT_USAGE
    done = ", ".join(f"{k} {v}" for k, v in sorted(result.outcomes.items())) or "nothing to run"
    print(f"sweep {args.target}: {result.planned} runs planned, {result.skipped} already in {args.out}; "
          f"this time: {done}")
    print(f"  {result.results_csv} and {len(result.plots)} plots; report: python -m deploy report {args.out}")
    return 130 if result.interrupted else 0
