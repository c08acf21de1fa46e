"""``python -m deploy sweep``: every combination of scenario x planner x latency x loss x seed, each
one a real ``python -m deploy run`` (all processes over Zenoh, lockstep) in ``DIR/runs/<run-id>``.

Resumable: a run whose ``summary.json`` exists is skipped (an interrupted one is redone, and
``--retry-failed`` redoes failed ones). A run that fails keeps a row with outcome ``failed``.
Planner variants (``--planners``): ``direct`` and ``fuzzy`` are the agent alone (no workcell, so
the link carries nothing and they run once per scenario and seed, with empty latency/loss);
``fuzzy+workcell`` is the paper (the workcell's collision-index search); ``fuzzy+vo`` has the
velocity-obstacle baseline in the workcell. ``direct+workcell`` and ``direct+vo`` work too.
At the end all runs in DIR go into ``DIR/results.csv`` (parameters and every summary.json field,
flattened with dots) and the plots are drawn (deploy.plots).

    python -m deploy sweep table1 --latency-ms 0,100,200,400,800 --loss 0,0.1,0.3 --seeds 3 --jobs 2 --out runs/t1
    python -m deploy sweep random-200 --planners direct,fuzzy,fuzzy+workcell,fuzzy+vo --jobs 2 --out runs/r200
"""

from __future__ import annotations

import argparse
import json
import logging
import os
import signal
import subprocess
import sys
import threading
from collections import Counter
from collections.abc import Iterable, Sequence
from concurrent.futures import ThreadPoolExecutor, as_completed
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from tqdm import tqdm

from cell.scenario import ScenarioError, list_scenarios, load_scenario
from deploy.procs import die_with_parent
from deploy.results import collect_rows, write_results
from deploy.suites import is_suite, write_suite
from protocol.cli import EXIT_USAGE
from robot_agent.planners import PLANNERS

log = logging.getLogger("deploy")
RUN_TIMEOUT_BASE_S = 60.0  # [s] wall allowance of one run on top of ...
RUN_TIMEOUT_PER_SIM_S = 2.0  # ... this many wall seconds per second of scenario duration
STOP_GRACE_S = 15.0  # [s] from SIGTERM to SIGKILL of a run that is over time or interrupted
MAX_JOBS = 8
STRATEGY_OF = {"workcell": "paper", "vo": "vo"}  # variant suffix -> workcell --strategy


@dataclass(frozen=True)
class Variant:
    """A named planner configuration: the agent's planner and the workcell's rule (None = none)."""

    name: str
    agent: str
    strategy: str | None

    @property
    def uses_link(self) -> bool:
        return self.strategy is not None


def parse_variant(name: str) -> Variant:
    """``fuzzy``, ``direct``, ``<agent>+workcell`` (the paper) or ``<agent>+vo``."""
    agent, _, suffix = name.partition("+")
    if agent not in PLANNERS or (suffix and suffix not in STRATEGY_OF):
        raise ValueError(f"planner variant {name!r}: expected <{'|'.join(PLANNERS)}>[+workcell|+vo]")
    return Variant(name, agent, STRATEGY_OF.get(suffix))


@dataclass(frozen=True)
class Job:
    """One run of the sweep; ``latency_ms``/``loss`` are None for variants that use no link."""

    scenario: str  # scenario name (for the run id)
    scenario_arg: str  # what `deploy run` loads: a shipped name or a path
    variant: Variant
    latency_ms: float | None
    loss: float | None
    seed: int
    duration_s: float

    @property
    def run_id(self) -> str:
        link = "nolink" if self.latency_ms is None else f"lat{self.latency_ms:g}_loss{self.loss:g}"
        return f"{self.scenario}__{self.variant.name}__{link}__s{self.seed}"

    def params(self) -> dict[str, Any]:
        return {"run_id": self.run_id, "variant": self.variant.name, "scenario": self.scenario, "seed": self.seed,
                "latency_ms": self.latency_ms, "loss": self.loss, "link_used": self.variant.uses_link,
                "agent_planner": self.variant.agent, "workcell_strategy": self.variant.strategy}

    def argv(self, out: Path, record: str | None, maps: bool) -> list[str]:
        argv = [sys.executable, "-m", "deploy", "run", self.scenario_arg, "--planner", self.variant.agent,
                "--seed", str(self.seed), "--out", str(out), "-q",
                "--latency-ms", repr(self.latency_ms or 0.0), "--loss", repr(self.loss or 0.0)]
        argv += ["--no-workcell"] if self.variant.strategy is None else ["--workcell-strategy", self.variant.strategy]
        if not maps:
            argv.append("--no-map")
        if record:
            argv += ["--record", str(out / record)]
        return argv


def parse_floats(text: str, what: str) -> list[float]:
    """``"0,100,200"`` -> [0.0, 100.0, 200.0] (ValueError naming ``what`` otherwise)."""
    try:
        values = [float(x) for x in text.split(",") if x.strip()]
    except ValueError:
        raise ValueError(f"{what}: expected comma-separated numbers, got {text!r}") from None
    if not values or any(v < 0 or v != v for v in values):
        raise ValueError(f"{what}: expected one or more numbers >= 0, got {text!r}")
    return values


def resolve_targets(target: str, out: Path) -> list[tuple[str, str, float]]:
    """(name, argument for `deploy run`, duration [s]) of each scenario of a name, path, list or suite."""
    if is_suite(target):
        paths = write_suite(target, out)
        return [(p.stem, str(p.resolve()), load_scenario(p).duration_s) for p in paths]
    out_list = []
    for part in [t for t in target.split(",") if t]:
        scenario = load_scenario(part)
        arg = part if part in list_scenarios() else str(Path(part).resolve())
        out_list.append((scenario.name, arg, scenario.duration_s))
    return out_list


def plan_jobs(targets: Sequence[tuple[str, str, float]], variants: Sequence[Variant], latencies: Sequence[float],
              losses: Sequence[float], seeds: Iterable[int]) -> list[Job]:
    """Every combination; a variant without a link runs once per scenario and seed."""
    jobs: dict[str, Job] = {}
    seeds = list(seeds)
    for name, arg, duration in targets:
        for v in variants:
            links = [(lat, loss) for lat in latencies for loss in losses] if v.uses_link else [(None, None)]
            for lat, loss in links:
                for seed in seeds:
                    job = Job(name, arg, v, lat, loss, seed, duration)
                    jobs.setdefault(job.run_id, job)
    return list(jobs.values())


def run_state(run_dir: Path, retry_failed: bool = False) -> str:
    """``"done"`` (skip), or ``"todo"`` for a missing, interrupted (or, when asked, failed) run."""
    try:
        s = json.loads((run_dir / "summary.json").read_text())
    except (OSError, json.JSONDecodeError):
        return "todo"
    if s.get("failure") == "interrupted" or (retry_failed and s.get("outcome") == "failed"):
        return "todo"
    return "done"


class _Runner:
    """Runs jobs as subprocesses; ``stop`` ends the running ones (SIGTERM, then SIGKILL)."""

    def __init__(self, runs_dir: Path, record: str | None, maps: bool) -> None:
        self.runs_dir, self.record, self.maps = runs_dir, record, maps
        self.stopping = threading.Event()
        self._lock = threading.Lock()
        self._running: dict[int, subprocess.Popen] = {}

    def run(self, job: Job) -> str:
        out = self.runs_dir / job.run_id
        out.mkdir(parents=True, exist_ok=True)
        (out / "params.json").write_text(json.dumps(job.params(), indent=2))
        if self.stopping.is_set():
            return "skipped"
        timeout = RUN_TIMEOUT_BASE_S + RUN_TIMEOUT_PER_SIM_S * job.duration_s
        with open(out / "deploy.log", "wb") as log_file:
            p = subprocess.Popen(job.argv(out, self.record, self.maps), stdin=subprocess.DEVNULL, stdout=log_file,
                                 stderr=subprocess.STDOUT, start_new_session=True,
                                 preexec_fn=die_with_parent if sys.platform.startswith("linux") else None)
            with self._lock:
                self._running[p.pid] = p
            try:
                p.wait(timeout=timeout)
                why = None
            except subprocess.TimeoutExpired:
                why = f"run exceeded {timeout:.0f} s wall time"
                _terminate(p)
            finally:
                with self._lock:
                    self._running.pop(p.pid, None)
        if self.stopping.is_set():
            return "interrupted"
        try:
            outcome = json.loads((out / "summary.json").read_text())["outcome"]
        except (OSError, json.JSONDecodeError, KeyError):
            tail = (out / "deploy.log").read_text(errors="replace").splitlines()[-10:]
            failure = why or f"deploy run exited with code {p.returncode} without a summary"
            stub = {**job.params(), "outcome": "failed", "failure": failure + "\n" + "\n".join(tail)}
            (out / "summary.json").write_text(json.dumps(stub, indent=2))
            outcome = "failed"
        return outcome

    def stop(self) -> None:
        self.stopping.set()
        with self._lock:
            running = list(self._running.values())
        for p in running:
            _terminate(p)


def _terminate(p: subprocess.Popen) -> None:
    if p.poll() is not None:
        return
    p.send_signal(signal.SIGTERM)  # deploy run stops its children and writes its summary
    try:
        p.wait(timeout=STOP_GRACE_S)
    except subprocess.TimeoutExpired:
        p.kill()
        p.wait()


@dataclass
class SweepResult:
    planned: int
    skipped: int
    outcomes: Counter
    results_csv: Path
    plots: list[Path]
    interrupted: bool = False


def sweep(target: str, out: Path, variants: Sequence[Variant], latencies: Sequence[float], losses: Sequence[float],
          seeds: int, jobs: int = 1, record: str | None = None, maps: bool = False, retry_failed: bool = False,
          progress: bool = True) -> SweepResult:
    """Run the sweep (see the module docstring); raises ScenarioError/ValueError on bad input."""
    out.mkdir(parents=True, exist_ok=True)
    targets = resolve_targets(target, out)
    planned = plan_jobs(targets, variants, latencies, losses, range(seeds))
    todo = [j for j in planned if run_state(out / "runs" / j.run_id, retry_failed) == "todo"]
    runner = _Runner(out / "runs", record, maps)
    outcomes: Counter[str] = Counter()
    interrupted = False
    bar = tqdm(total=len(todo), desc=f"sweep {target}", unit="run", file=sys.stderr, disable=not progress,
               dynamic_ncols=True)
    pool = ThreadPoolExecutor(max_workers=max(1, jobs))
    try:
        futures = [pool.submit(runner.run, j) for j in todo]
        for fut in as_completed(futures):
            outcomes[fut.result()] += 1
            bar.update(1)
            bar.set_postfix({k: v for k, v in sorted(outcomes.items())}, refresh=False)
    except KeyboardInterrupt:
        interrupted = True
        runner.stop()
    finally:
        pool.shutdown(wait=True, cancel_futures=True)
        bar.close()
    rows = collect_rows(out)
    results = write_results(rows, out / "results.csv")
    from deploy.plots import write_plots  # matplotlib only once the runs are done

    plots = write_plots(rows, out)
    return SweepResult(len(planned), len(planned) - len(todo), outcomes, results, plots, interrupted)


def add_sweep_parser(sub: Any) -> None:
    s = sub.add_parser("sweep", help="run every scenario x planner x latency x loss x seed combination")
    s.add_argument("target", help=f"shipped scenario ({', '.join(list_scenarios())}), a YAML path, a comma list "
                                  "of them, or a suite random-N")
    s.add_argument("--latency-ms", default="0", help="comma-separated one-way latencies [ms] (default 0)")
    s.add_argument("--loss", default="0", help="comma-separated loss probabilities (default 0)")
    s.add_argument("--seeds", type=int, default=1, help="seeds 0..N-1 per combination (default 1)")
    s.add_argument("--planners", "--planner", dest="planners", default="fuzzy+workcell",
                   help="comma-separated variants: direct, fuzzy, fuzzy+workcell (the paper), fuzzy+vo")
    s.add_argument("--jobs", type=int, default=1, help=f"runs in parallel (1..{MAX_JOBS}; each run is 3+ processes)")
    s.add_argument("--out", type=Path, required=True, help="sweep folder (runs/, results.csv, plots)")
    s.add_argument("--record", nargs="?", const="bus.mcap", default=None, metavar="NAME.mcap",
                   help="record each run's bus into runs/<run-id>/NAME.mcap (default name bus.mcap)")
    s.add_argument("--maps", action="store_true", help="draw map.png for every run")
    s.add_argument("--retry-failed", action="store_true", help="redo runs whose outcome is failed")


def _interrupt(signum: int, frame: Any) -> None:
    raise KeyboardInterrupt


def cmd_sweep(args: argparse.Namespace) -> int:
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
        if args.seeds < 1 or not 1 <= args.jobs <= MAX_JOBS:
            raise ValueError(f"--seeds must be >= 1 and --jobs in 1..{MAX_JOBS}")
        if not variants:
            raise ValueError("--planners: name at least one variant")
        result = sweep(args.target, args.out, variants, latencies, losses, args.seeds, args.jobs, args.record,
                       args.maps, args.retry_failed, progress=not os.environ.get("DEPLOY_NO_PROGRESS"))
    except (ScenarioError, ValueError) as exc:
        print(f"deploy sweep: {exc}", file=sys.stderr)
        return EXIT_USAGE
    done = ", ".join(f"{k} {v}" for k, v in sorted(result.outcomes.items())) or "nothing to run"
    print(f"sweep {args.target}: {result.planned} runs planned, {result.skipped} already in {args.out}; "
          f"this time: {done}")
    print(f"  {result.results_csv} and {len(result.plots)} plots; report: python -m deploy report {args.out}")
    return 130 if result.interrupted else 0
