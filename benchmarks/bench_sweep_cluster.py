"""Benchmark: one small sweep with ``--jobs N`` and with ``--cluster local:N``, side by side.

Each round runs the same plan twice, each time as a whole ``python -m deploy sweep`` command into
a fresh folder (so the cluster's start and close are counted), first with ``--jobs`` and then on
a LocalCluster of as many workers, and prints the wall time and runs per minute of each and their
ratio. Not a test.

    python benchmarks/bench_sweep_cluster.py                                  # table1 x 4 seeds x fuzzy, N = 2
    python benchmarks/bench_sweep_cluster.py --seeds 8 --planners direct,fuzzy --rounds 2
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def timed_sweep(flags: list[str], out: Path) -> float:
    """Wall time [s] of one ``deploy sweep`` command (which must succeed)."""
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-m", "deploy", "sweep", *flags, "--out", str(out)], check=True,
                   stdout=subprocess.DEVNULL, env=dict(os.environ, DEPLOY_NO_PROGRESS="1"))
    return time.perf_counter() - t0


def main(target: str, planners: str, seeds: int, workers: int, rounds: int) -> None:
    plan = [target, "--planners", planners, "--seeds", str(seeds)]
    runs = seeds * len(planners.split(","))  # one latency and one loss (the defaults)
    ways = {f"--jobs {workers}": ["--jobs", str(workers)], f"--cluster local:{workers}": ["--cluster", f"local:{workers}"]}
    walls: dict[str, list[float]] = {name: [] for name in ways}
    with tempfile.TemporaryDirectory(prefix="bench-sweep-") as tmp:
        for r in range(rounds):
            for name, flags in ways.items():
                walls[name].append(timed_sweep(plan + flags, Path(tmp) / f"{r}-{flags[0][2:]}"))
                print(f"round {r + 1}: {name:<18} {walls[name][-1]:6.1f} s", flush=True)
    print(f"\n{target} x {seeds} seeds x {planners} ({runs} runs), median of {rounds}:")
    for name, w in walls.items():
        print(f"  {name:<18} {statistics.median(w):6.1f} s  {runs * 60 / statistics.median(w):5.1f} runs/min")
    jobs, cluster = (statistics.median(w) for w in walls.values())
    print(f"  cluster / jobs wall time: {cluster / jobs:.2f}")


if __name__ == "__main__":
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--target", default="table1")
    p.add_argument("--planners", default="fuzzy")
    p.add_argument("--seeds", type=int, default=4)
    p.add_argument("--workers", type=int, default=2, help="--jobs N and local:N")
    p.add_argument("--rounds", type=int, default=1)
    a = p.parse_args()
    main(a.target, a.planners, a.seeds, a.workers, a.rounds)
