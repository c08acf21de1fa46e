"""Benchmark: how long the processes of a run take to come up, against what they cannot avoid.

Measured side by side in one run (not a test), median over ``--repeat``:

1. the floors: a bare interpreter (``python -c pass``) and one that imports what every process
   needs whatever it does (numpy, pydantic, zenoh);
2. each process's own imports (``python -c "import world_sim.main"`` ...) and ``deploy.cli``'s;
3. ``ready_s`` of ``python -m deploy run table1 --insecure``: from the harness's start (hub, then
   the children) to every liveliness token up, and the whole command's wall time (its own imports,
   the run, the summary); with the children forked from the fork server (``deploy.prefork``, the
   default) and with an interpreter started for each (``FMS_PREFORK=0``, as before it), interleaved.

Target: every process ready within 0.4 s.

    .venv/bin/python benchmarks/bench_startup.py
    .venv/bin/python benchmarks/bench_startup.py --repeat 9
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
TIMEOUT_S = 300.0  # [s] one child
TARGET_READY_S = 0.4

IMPORTS = {
    "python -c pass": "pass",
    "import numpy, pydantic, zenoh": "import numpy, pydantic, zenoh",
    "import world_sim.main": "import world_sim.main",
    "import robot_agent.main": "import robot_agent.main",
    "import workcell_server.main": "import workcell_server.main",
    "import deploy.cli": "import deploy.cli",
}


MODES = {"forked (deploy.prefork)": "1", "an interpreter each (FMS_PREFORK=0)": "0"}


def timed(argv: list[str], prefork: str = "1") -> float:
    t0 = time.perf_counter()
    subprocess.run([sys.executable, *argv], cwd=ROOT, check=True, timeout=TIMEOUT_S,
                   env=dict(os.environ, FMS_PREFORK=prefork), stdin=subprocess.DEVNULL,
                   stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return time.perf_counter() - t0


def run_once(out: Path, prefork: str) -> tuple[float, float]:
    """(ready_s, wall time of the whole command [s]) of one ``deploy run table1``."""
    wall = timed(["-m", "deploy", "run", "table1", "--quiet", "--no-map", "--insecure", "--out", str(out)], prefork)
    ready = json.loads((out / "summary.json").read_text()).get("ready_s")
    if ready is None:
        raise RuntimeError(f"deploy run wrote no ready_s in {out / 'summary.json'}")
    return float(ready), wall


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5, help="runs of each measurement (default %(default)s)")
    args = ap.parse_args()
    rows: dict[str, list[float]] = {k: [] for k in IMPORTS}
    ready: dict[str, list[float]] = {m: [] for m in MODES}
    wall: dict[str, list[float]] = {m: [] for m in MODES}
    with tempfile.TemporaryDirectory(prefix="bench-startup-") as tmp:
        for i in range(args.repeat):  # interleaved, so that a busy moment of the machine hits all alike
            for label, code in IMPORTS.items():
                rows[label].append(timed(["-c", code]))
            for mode, flag in MODES.items():
                r, w = run_once(Path(tmp) / f"run{i}-{flag}", flag)
                ready[mode].append(r)
                wall[mode].append(w)
    print(f"start-up, median of {args.repeat} [s]")
    for label, times in rows.items():
        print(f"  {label:<40} {statistics.median(times):6.3f}")
    print(f"deploy run table1 --insecure, children {' | '.join(MODES)}   [s]")
    med = {m: (statistics.median(ready[m]), statistics.median(wall[m])) for m in MODES}
    (fr, fw), (er, ew) = med.values()
    print(f"  {'ready_s':<40} {fr:6.3f} | {er:6.3f}   x{er / fr:.2f}   (target <= {TARGET_READY_S})")
    print(f"  {'whole command':<40} {fw:6.3f} | {ew:6.3f}   x{ew / fw:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
