"""``python -m deploy oracle``: could any robot have made it? The relaxed full-knowledge search of
``cell.oracle`` over one scenario, a list, a folder of scenario files, a generated suite or a
sweep folder, one row per scenario in oracle.csv.

A sweep folder's oracle.csv is what ``deploy report`` uses to split collisions into avoidable (the
oracle found a collision-free way) and unavoidable, and to put each planner's time ratio next to
the oracle's.

    python -m deploy oracle shop_floor                   # prints the verdict
    python -m deploy oracle runs/sweep                   # -> runs/sweep/oracle.csv
    python -m deploy oracle fms-200 --out oracle.csv
"""

from __future__ import annotations

import argparse
import csv
import sys
import time
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from cell.oracle import CELL_M, oracle
from cell.routing import route_lengths
from cell.scenario import Scenario, ScenarioError, load_scenario
from deploy.results import number_or_none
from deploy.suites import generate_suite, is_suite
from protocol.cli import EXIT_USAGE

COLUMNS = ("scenario", "way", "oracle_time_s", "lower_bound_s", "oracle_time_ratio", "reason", "trapped_at_s",
           "cell_m", "compute_s")


@dataclass(frozen=True)
class OracleRow:
    """The oracle's verdict on one scenario: every robot has a way (each on its own), the
    latest of their earliest arrivals, and that over the route lower bound (as time_ratio is)."""

    scenario: str
    way: bool
    oracle_time_s: float | None
    lower_bound_s: float | None
    reason: str  # the first robot's without a way, else "reached"
    trapped_at_s: float | None
    cell_m: float
    compute_s: float

    @property
    def oracle_time_ratio(self) -> float | None:
        if self.oracle_time_s is None or not self.lower_bound_s:
            return None
        return self.oracle_time_s / self.lower_bound_s

    def as_row(self) -> dict[str, Any]:
        return {"scenario": self.scenario, "way": self.way, "oracle_time_s": self.oracle_time_s,
                "lower_bound_s": self.lower_bound_s, "oracle_time_ratio": self.oracle_time_ratio,
                "reason": self.reason, "trapped_at_s": self.trapped_at_s, "cell_m": self.cell_m,
                "compute_s": round(self.compute_s, 4)}


def _route_bound(scenario: Scenario) -> float | None:
    """The scenario's lower_bound_s as the world computes it: the longest robot's shortest route / top speed."""
    lengths = route_lengths(scenario)
    if not lengths or None in lengths:
        return None
    return max(length / r.max_speed_mps for length, r in zip(lengths, scenario.robots, strict=True))


def oracle_row(scenario: Scenario, cell_m: float = CELL_M) -> OracleRow:
    """The oracle over every robot of ``scenario``."""
    t0 = time.perf_counter()
    results = oracle(scenario, cell_m)
    missing = [r for r in results if not r.way]
    times = [r.t_s for r in results if r.t_s is not None]
    return OracleRow(scenario=scenario.name, way=not missing,
                     oracle_time_s=max(times) if times and not missing else None,
                     lower_bound_s=_route_bound(scenario), reason=missing[0].reason if missing else "reached",
                     trapped_at_s=missing[0].trapped_at_s if missing else None, cell_m=cell_m,
                     compute_s=time.perf_counter() - t0)


def _sweep_scenarios(folder: Path) -> list[Scenario]:
    """The scenarios of a sweep folder's results.csv: its scenarios/ files, or shipped names."""
    names = []
    with open(folder / "results.csv", newline="") as f:
        for r in csv.DictReader(f):
            if r.get("scenario") and r["scenario"] not in names:
                names.append(r["scenario"])
    out = []
    for name in names:
        path = folder / "scenarios" / f"{name}.yaml"
        out.append(load_scenario(path if path.is_file() else name))
    return out


def resolve(target: str) -> tuple[list[Scenario], Path | None]:
    """The scenarios ``target`` names and the default output file (a sweep folder's oracle.csv)."""
    path = Path(target)
    if path.is_dir():
        if (path / "results.csv").is_file():
            return _sweep_scenarios(path), path / "oracle.csv"
        files = sorted([*path.glob("*.yaml"), *path.glob("*.yml")])
        if not files:
            raise ValueError(f"{target}: a folder with neither results.csv nor scenario files (*.yaml)")
        return [load_scenario(p) for p in files], None
    if is_suite(target):
        return generate_suite(target), None
    return [load_scenario(part) for part in target.split(",") if part], None


def write_rows(rows: Iterable[OracleRow], path: Path) -> None:
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=COLUMNS)
        w.writeheader()
        for r in rows:
            w.writerow(r.as_row())


def read_oracle(path: str | Path) -> dict[str, OracleRow]:
    """An oracle.csv as {scenario: row}."""
    out = {}
    with open(path, newline="") as f:
        for r in csv.DictReader(f):
            out[r["scenario"]] = OracleRow(
                scenario=r["scenario"], way=r["way"].strip().lower() == "true",
                oracle_time_s=number_or_none(r["oracle_time_s"]), lower_bound_s=number_or_none(r["lower_bound_s"]),
                reason=r["reason"], trapped_at_s=number_or_none(r["trapped_at_s"]),
                cell_m=number_or_none(r["cell_m"]) or CELL_M, compute_s=number_or_none(r["compute_s"]) or 0.0)
    return out


def format_rows(rows: Sequence[OracleRow]) -> list[str]:
    """One line per scenario, then the totals."""
    lines = []
    for r in rows:
        if r.way:
            ratio = "-" if r.oracle_time_ratio is None else f"{r.oracle_time_ratio:.3f}"
            lines.append(f"{r.scenario}: a collision-free way exists, {r.oracle_time_s:.1f} s (ratio {ratio})")
        else:
            at = f" at {r.trapped_at_s:.1f} s" if r.trapped_at_s is not None else ""
            lines.append(f"{r.scenario}: NO collision-free way ({r.reason}{at})")
    ways = sum(r.way for r in rows)
    lines.append(f"{ways} of {len(rows)} scenario(s) have a collision-free way; "
                 f"{sum(r.compute_s for r in rows):.1f} s of search")
    return lines


def add_oracle_parser(sub: Any) -> None:
    o = sub.add_parser("oracle", help="does any collision-free way to the goal exist? (relaxed full-knowledge search)")
    o.add_argument("target", help="scenario name or file, comma list, folder of *.yaml, suite (random-N, fms-N) "
                                  "or sweep folder (writes DIR/oracle.csv)")
    o.add_argument("--out", type=Path, default=None, help="CSV file to write (default: a sweep folder's oracle.csv)")
    o.add_argument("--cell", type=float, default=CELL_M, dest="cell_m", help=f"grid cell [m] (default {CELL_M})")
    o.add_argument("--quiet", action="store_true", help="print only the totals")


def cmd_oracle(args: argparse.Namespace) -> int:
    if not args.cell_m > 0.0:
        print(f"deploy oracle: --cell: must be > 0, got {args.cell_m}", file=sys.stderr)
        return EXIT_USAGE
    try:
        scenarios, default_out = resolve(args.target)
        rows = [oracle_row(s, args.cell_m) for s in scenarios]
    except (ScenarioError, OSError, ValueError) as exc:
        print(f"deploy oracle: {exc}", file=sys.stderr)
        return EXIT_USAGE
    lines = format_rows(rows)
    print("\n".join(lines[-1:] if args.quiet else lines))
    out = args.out or default_out
    if out is not None:
        try:
            write_rows(rows, out)
        except OSError as exc:
            print(f"deploy oracle: --out {out}: {exc.strerror or exc}", file=sys.stderr)
            return EXIT_USAGE
        print(f"oracle written to {out}")
    return 0
