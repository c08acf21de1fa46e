"""Time one FuzzyPlanner.step against scikit-fuzzy's ControlSystemSimulation on the same inputs.

    /tmp/venv/bin/python benchmarks/bench_planner.py [--n 2000]

scikit-fuzzy runs only the steering inference (dead-reckoning + 7 safeties -> steer), built
as in tests/robot_agent/test_fuzzy.py; the planner step also classifies the reading, computes
sector depths and the speed, so the ratio understates the inference speed-up.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
import warnings
from pathlib import Path

import numpy as np

from robot_agent.fuzzy_planner import FuzzyPlanner

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "robot_agent"))


def main(n: int) -> None:
    import test_fuzzy  # the skfuzzy twin of the rule base

    warnings.simplefilter("ignore")
    planner = FuzzyPlanner.from_package()
    rng = np.random.default_rng(0)
    ranges = rng.uniform(0.15, 5.0, (n, 16))
    targets = rng.uniform(-5.0, 5.0, (n, 2))
    t_ours = np.empty(n)
    outs = []
    for i in range(n):
        t0 = time.perf_counter()
        out = planner.step(ranges[i], (0.0, 0.0, 0.0), (targets[i, 0], targets[i, 1]), 0.3,
                           math.radians(100.0))
        t_ours[i] = time.perf_counter() - t0
        outs.append(out)
    sim = test_fuzzy._skfuzzy_system(*test_fuzzy._tables())
    m = min(n, 200)
    t_sk = np.empty(m)
    for i in range(m):
        phi = math.degrees(math.atan2(targets[i, 1], targets[i, 0]))
        t0 = time.perf_counter()
        sim.input["dr"] = phi
        sim.input["w"] = 1.0
        for k, t in enumerate(outs[i].safety):
            sim.input[f"s{k}"] = float(max(t, 1e-3))
        sim.compute()
        _ = sim.output["steer"]
        t_sk[i] = time.perf_counter() - t0
    a, b = np.median(t_ours) * 1e6, np.median(t_sk) * 1e6
    print(f"FuzzyPlanner.step median {a:.1f} us over {n} readings")
    print(f"skfuzzy ControlSystemSimulation median {b:.1f} us over {m} inputs")
    print(f"ratio skfuzzy / planner = {b / a:.0f}x")


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--n", type=int, default=2000)
    main(ap.parse_args().n)
