"""What a sweep runs: planner variants (``fuzzy``, ``direct``, ``<agent>+workcell``, ``<agent>+vo``),
the scenarios of a target (a shipped name, a path, a comma list or a suite), every combination of
scenario x variant x latency x loss x seed as a ``Job`` (with its run id and ``deploy run`` command
line), and whether a run folder is already done.

    jobs = plan_jobs(resolve_targets("table1", out), [parse_variant("fuzzy+workcell")], [0, 200], [0], range(3))
    todo = [j for j in jobs if run_state(out / "runs" / j.run_id) == "todo"]
"""

from __future__ import annotations

import sys
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from cell.scenario import list_scenarios, load_scenario
from deploy.children import run_parser
from deploy.suites import is_suite, write_suite
from deploy.summary import RunSummary
from protocol.cli import child_argv
from robot_agent.planners import PLANNERS
from workcell_server.strategy import DEFAULT_STRATEGY

STRATEGY_OF = {"workcell": "paper", "vo": "vo", "spacetime": "spacetime"}  # variant suffix -> workcell --strategy


@dataclass(frozen=True)
class Variant:
    """A named planner configuration: the agent's planner and the workcell's rule (None = none)."""

    name: str
    agent: str
    strategy: str | None

    @property
    def uses_link(self) -> bool:
        """Whether the variant has a workcell, so the link's latency and loss matter."""
        return self.strategy is not None


def parse_variant(name: str) -> Variant:
    """``fuzzy``, ``direct``, ``<agent>+workcell`` (the paper), ``<agent>+vo`` or ``<agent>+spacetime``."""
    agent, _, suffix = name.partition("+")
    if agent not in PLANNERS or (suffix and suffix not in STRATEGY_OF):
        raise ValueError(f"planner variant {name!r}: expected <{'|'.join(PLANNERS)}>[+workcell|+vo|+spacetime]")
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
    fleet: int | None = None  # robots (deploy run --fleet), None: the scenario's

    @property
    def run_id(self) -> str:
        """``<scenario>__<variant>__<lat..._loss... | nolink>__s<seed>[__f<fleet>]``: the run's folder name."""
        link = "nolink" if self.latency_ms is None else f"lat{self.latency_ms:g}_loss{self.loss:g}"
        fleet = "" if self.fleet is None else f"__f{self.fleet}"
        return f"{self.scenario}__{self.variant.name}__{link}__s{self.seed}{fleet}"

    def params(self) -> dict[str, Any]:
        """The run's parameters, as params.json and the PARAM_COLUMNS of results.csv hold them."""
        return {"run_id": self.run_id, "variant": self.variant.name, "scenario": self.scenario, "seed": self.seed,
                "latency_ms": self.latency_ms, "loss": self.loss, "link_used": self.variant.uses_link,
                "agent_planner": self.variant.agent, "workcell_strategy": self.variant.strategy, "fleet": self.fleet}

    def argv(self, out: Path, record: str | None, maps: bool) -> list[str]:
        """``python -m deploy run ...`` for this job, built with the run parser itself."""
        strategy = self.variant.strategy
        flags = child_argv(run_parser(), scenario=self.scenario_arg, planner=self.variant.agent, seed=self.seed,
                           out=out, quiet=True, latency_ms=self.latency_ms or 0.0, loss=self.loss or 0.0,
                           no_workcell=strategy is None, workcell_strategy=strategy or DEFAULT_STRATEGY,
                           no_map=not maps, record=out / record if record else None, fleet=self.fleet)
        return [sys.executable, "-m", "deploy", "run", *flags]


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
              losses: Sequence[float], seeds: Iterable[int], fleets: Sequence[int | None] = (None,)) -> list[Job]:
    """Every combination; a variant without a link runs once per scenario, seed and fleet size."""
    jobs: dict[str, Job] = {}
    seeds = list(seeds)
    for name, arg, duration in targets:
        for fleet in fleets:
            for v in variants:
                links = [(lat, loss) for lat in latencies for loss in losses] if v.uses_link else [(None, None)]
                for lat, loss in links:
                    for seed in seeds:
                        job = Job(name, arg, v, lat, loss, seed, duration, fleet)
                        jobs.setdefault(job.run_id, job)
    return list(jobs.values())


def run_state(run_dir: Path, retry_failed: bool = False) -> str:
    """``"done"`` (skip), or ``"todo"`` for a missing, unreadable, interrupted (or, when asked,
    failed) run."""
    try:
        s = RunSummary.read(run_dir / "summary.json")
    except (OSError, ValueError):
        return "todo"
    if s.failure == "interrupted" or (retry_failed and s.outcome == "failed"):
        return "todo"
    return "done"
