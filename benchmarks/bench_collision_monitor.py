"""Benchmark: the moving-obstacle suites with and without the onboard collision monitor, side by side.

Runs each scene in process (lockstep, deterministic), one after another on one core, with the default
planner and workcell, once with the monitor and once without, and prints per suite the outcome counts
(reached / collision / timeout / other), the mean time ratio over the scenes reached in both runs and
over all reached, the ticks the monitor slowed and stopped the robot, the scenes whose outcome changed,
and for every collision where the other body was relative to the robot's heading (front within 45 deg,
front-side to 90, rear-side to 135, rear beyond) and the robot's speed: braking cannot avoid what
comes from behind, and the monitor acts on nothing behind the robot's lateral line. Also
table1's time ratio. Not a test.

    python benchmarks/bench_collision_monitor.py                         # random 0-99, fms 0-59
    python benchmarks/bench_collision_monitor.py --random 20 --fms 10
"""

from __future__ import annotations

import argparse
import logging
import math
import statistics
import time
from collections import Counter
from dataclasses import dataclass

from cell.scenario import Scenario, load_scenario, scenario_from_dict
from deploy.fms_suite import fms_scenario
from deploy.inprocess import InprocessResult, run_inprocess
from deploy.suites import random_scenario

ZONES_DEG = ((45.0, "front"), (90.0, "front-side"), (135.0, "rear-side"), (180.0, "rear"))  # |bearing| up to


@dataclass(frozen=True)
class Run:
    name: str
    outcome: str
    time_ratio: float | None
    slow_ticks: int
    stop_ticks: int
    hits: tuple[str, ...]  # per collision: "front|side|rear v=0.30 with <id>"


def _hit_where(result: InprocessResult) -> tuple[str, ...]:
    """Where each collision came from, relative to the robot's heading, and the robot's speed the tick
    before (the world stops a robot that collides)."""
    rows = result.world.trajectory_rows()
    out = []
    for rid, robot in result.summary.robots.items():
        for c in robot.collisions:
            before = max((r["t"] for r in rows if r["t"] < c.t - 1e-6), default=c.t)
            me = next((r for r in rows if r["id"] == rid and abs(r["t"] - before) < 1e-6), None)
            other = next((r for r in rows if r["id"] == c.other_id and abs(r["t"] - c.t) < 1e-6), None)
            if me is None or other is None:
                out.append(f"static v={me['v'] if me else float('nan'):.2f} with {c.other_id}")
                continue
            bearing = math.degrees(math.atan2(other["y"] - me["y"], other["x"] - me["x"]) - me["theta"])
            bearing = (bearing + 180.0) % 360.0 - 180.0
            where = next(zone for limit, zone in ZONES_DEG if abs(bearing) <= limit)
            out.append(f"{where} ({bearing:+.0f} deg) v={me['v']:.2f} with {c.other_id}")
    return tuple(out)


def run_one(scenario: Scenario, monitor: bool) -> Run:
    try:
        result = run_inprocess(scenario, collision_monitor=monitor)
    except RuntimeError as exc:
        return Run(scenario.name, f"failed: {exc}", None, 0, 0, ())
    s = result.summary
    return Run(scenario.name, s.outcome, s.time_ratio, s.monitor_slow_ticks, s.monitor_stop_ticks,
               _hit_where(result) if s.outcome == "collision" else ())


def _mean(xs: list[float]) -> str:
    return f"{statistics.fmean(xs):.3f}" if xs else "-"


def report(title: str, scenes: list[Scenario]) -> None:
    t0 = time.monotonic()
    runs = {on: [run_one(s, on) for s in scenes] for on in (False, True)}
    print(f"\n## {title}: {len(scenes)} scenes ({time.monotonic() - t0:.0f} s)")
    print(f"{'':14}{'reached':>8}{'collision':>10}{'timeout':>8}{'other':>6}{'ratio(all)':>11}"
          f"{'ratio(both)':>12}{'slow ticks':>11}{'stop ticks':>11}")
    both = [i for i in range(len(scenes)) if all(runs[on][i].outcome == "reached" for on in runs)]
    for on, label in ((False, "monitor off"), (True, "monitor on")):
        rs = runs[on]
        n = Counter(r.outcome for r in rs)
        other = len(rs) - n["reached"] - n["collision"] - n["timeout"]
        ratios = [r.time_ratio for r in rs if r.outcome == "reached" and r.time_ratio is not None]
        ratios_both = [rs[i].time_ratio for i in both if rs[i].time_ratio is not None]
        print(f"{label:14}{n['reached']:>8}{n['collision']:>10}{n['timeout']:>8}{other:>6}{_mean(ratios):>11}"
              f"{_mean(ratios_both):>12}{sum(r.slow_ticks for r in rs):>11}{sum(r.stop_ticks for r in rs):>11}")
    for off, on in zip(runs[False], runs[True], strict=True):
        if off.outcome != on.outcome:
            print(f"  {off.name}: {off.outcome} -> {on.outcome} (slow {on.slow_ticks}, stop {on.stop_ticks})")
    for on, label in ((False, "off"), (True, "on")):
        where = Counter(h.split(" ")[0] for r in runs[on] for h in r.hits)
        print(f"  collisions with the monitor {label}, by where the other body was: {dict(where)}")
        for r in runs[on]:
            for h in r.hits:
                print(f"    {r.name}: {h}")


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--random", type=int, default=100, help="random suite scenes 0..N-1")
    p.add_argument("--fms", type=int, default=60, help="fms suite scenes 0..N-1")
    args = p.parse_args()
    logging.basicConfig(level=logging.ERROR)  # the agents' warnings (e.g. dropped subgoals) are not the figures
    table1 = load_scenario("table1")
    for on in (False, True):
        s = run_inprocess(table1, collision_monitor=on).summary
        print(f"table1, monitor {'on ' if on else 'off'}: {s.outcome}, time ratio {s.time_ratio:.3f}, "
              f"slow {s.monitor_slow_ticks} stop {s.monitor_stop_ticks} ticks")
    if args.random:
        report("random", [scenario_from_dict(random_scenario(i), f"random-{i}") for i in range(args.random)])
    if args.fms:
        report("fms", [scenario_from_dict(fms_scenario(i), f"fms-{i}") for i in range(args.fms)])


if __name__ == "__main__":
    main()
