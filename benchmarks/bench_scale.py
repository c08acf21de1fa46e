"""Benchmark: the scale of one cell: 20 robots (20 agent processes) and 100 moving obstacles in lockstep.

Measured in one run (not a test):

1. lockstep ticks/s of ``python -m deploy run`` on a generated 40 m x 30 m floor: ``--robots``
   AMRs (each its own ``robot_agent`` process) crossing it in lanes, ``--obstacles`` vehicles
   patrolling across their lanes (half with routes the workcell knows), for ``--sim-s`` seconds
   of sim time; world.json's ticks over its wall time (start-up excluded), and ready_s;
2. one workcell decision for that many robots and vehicles at t = 0, in process: the median over
   ``--decisions`` calls of ``decide`` of the ``paper`` and ``spacetime`` strategies (with the
   floor's layout and the known routes, as the workcell builds them), side by side.

    .venv/bin/python benchmarks/bench_scale.py
    .venv/bin/python benchmarks/bench_scale.py --robots 10 --obstacles 50 --sim-s 10
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from cell.routing import Layout
from cell.scenario import scenario_from_dict
from workcell_server.config import load_workcell_config
from workcell_server.planner import WorkcellPlanner
from workcell_server.routes import RouteManager
from workcell_server.spacetime import SpacetimePlanner
from workcell_server.views import MoverView, RobotView

ROOT = Path(__file__).resolve().parent.parent
W, H = 40.0, 30.0  # [m] floor
RUN_TIMEOUT_S = 900.0


def scale_scenario(robots: int, obstacles: int, sim_s: float, seed: int = 0) -> dict[str, Any]:
    """A floor with ``robots`` AMRs crossing it west -> east in lanes and ``obstacles`` vehicles
    patrolling north <-> south across the lanes, spaced so that nothing starts touching anything."""
    rng = np.random.default_rng(seed)
    lane = H / (robots + 1)
    amrs = [{"id": f"amr{i + 1}", "start": [1.5, round(lane * (i + 1), 2)], "heading": 0,
             "goal": [W - 1.5, round(lane * (i + 1) + rng.uniform(-0.3, 0.3), 2)], "max_speed": 0.4,
             "max_turn_rate": 100, "max_accel": 0.5, "radius": 0.25} for i in range(robots)]
    cols = np.linspace(5.0, W - 5.0, obstacles)
    vehicles = []
    for j, x in enumerate(cols):
        y0 = float(rng.uniform(1.0, H - 1.0))
        # start between two lanes, so no vehicle starts on a robot
        y0 = round(float((np.floor(y0 / lane) + 0.5) * lane), 2) if robots else y0
        vehicles.append({"id": f"v{j + 1}", "kind": "agv" if j % 2 == 0 else "cart", "route_known": j % 2 == 0,
                         "waypoints": [[round(float(x), 2), y0], [round(float(x), 2), 0.8 if j % 4 < 2 else H - 0.8]],
                         "repeat": "patrol", "speed": round(float(rng.uniform(0.15, 0.35)), 2), "radius": 0.2})
    return {"version": 2, "name": f"scale_{robots}x{obstacles}", "dt": 0.1, "duration": sim_s, "seed": seed,
            "goal_tolerance": 0.2, "robots": amrs, "obstacles": vehicles,
            "walls": [[[0, 0], [W, 0], [W, H], [0, H], [0, 0]]]}


def lockstep(doc: dict[str, Any], tmp: Path) -> dict[str, float]:
    path = tmp / f"{doc['name']}.yaml"
    path.write_text(yaml.safe_dump(doc, sort_keys=False))
    out = tmp / "run"
    t0 = time.perf_counter()
    proc = subprocess.run([sys.executable, "-m", "deploy", "run", str(path), "--quiet", "--no-map", "--insecure",
                           "--out", str(out)], cwd=ROOT, stdin=subprocess.DEVNULL, capture_output=True,
                          timeout=RUN_TIMEOUT_S)
    wall = time.perf_counter() - t0
    world = out / "world.json"
    if not world.exists():
        raise RuntimeError(f"deploy run (exit {proc.returncode}) wrote no world.json:\n"
                           + "\n".join(proc.stdout.decode(errors="replace").splitlines()[-15:]))
    stats = json.loads(world.read_text())
    if stats.get("failure"):
        raise RuntimeError(f"deploy run: {stats['failure']}")
    summary = json.loads((out / "summary.json").read_text())
    return {"ticks": stats["ticks"], "wall_s": stats["wall_time_s"], "ready_s": summary.get("ready_s") or 0.0,
            "command_s": wall}


def views(doc: dict[str, Any]) -> tuple[list[RobotView], list[MoverView]]:
    """The robots and vehicles of the scenario at t = 0 as the workcell sees them."""
    sc = scenario_from_dict(doc, doc["name"])
    robots = [RobotView(id=r.id, t_s=0.0, x=r.start[0], y=r.start[1], theta=r.heading_rad, v=r.max_speed_mps,
                        omega=0.0, goal=r.goal, max_speed_mps=r.max_speed_mps,
                        max_turn_rate_radps=r.max_turn_rate_radps, max_accel_mps2=r.max_accel_mps2,
                        radius_m=r.radius_m) for r in sc.robots]
    movers = []
    for o in sc.obstacles:
        (x0, y0), (x1, y1) = o.waypoints[0], o.waypoints[1]
        d = float(np.hypot(x1 - x0, y1 - y0)) or 1.0
        movers.append(MoverView(id=o.id, t_s=0.0, x=x0, y=y0, vx=o.speed_mps * (x1 - x0) / d,
                                vy=o.speed_mps * (y1 - y0) / d, radius_m=o.radius_m))
    return robots, movers


def decision_ms(doc: dict[str, Any], count: int) -> dict[str, float]:
    sc = scenario_from_dict(doc, doc["name"])
    cfg = load_workcell_config()
    robots, movers = views(doc)
    known = {o.id: o for o in sc.obstacles if o.route_known}
    layout = Layout.from_scenario(sc)  # as the workcell builds them (workcell_server.main)
    routes = RouteManager.knowing(layout, list(known.values()))
    planners = {"paper": WorkcellPlanner(cfg, sc.dt_s),
                "spacetime": SpacetimePlanner(cfg, sc.dt_s, routes=routes, known_routes=known)}
    out = {}
    for name, planner in planners.items():
        times = []
        for _ in range(count):
            t0 = time.perf_counter()
            planner.decide(robots, movers, 0.0)
            times.append(time.perf_counter() - t0)
        out[name] = 1e3 * statistics.median(times)
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--robots", type=int, default=20)
    ap.add_argument("--obstacles", type=int, default=100)
    ap.add_argument("--sim-s", type=float, default=10.0, help="sim time of the lockstep run [s]")
    ap.add_argument("--decisions", type=int, default=20, help="workcell decisions timed per strategy")
    args = ap.parse_args()
    doc = scale_scenario(args.robots, args.obstacles, args.sim_s)
    scenario_from_dict(doc, doc["name"])  # a bad floor fails here, not in the run
    dec = decision_ms(doc, args.decisions)
    with tempfile.TemporaryDirectory(prefix="bench-scale-") as tmp:
        run = lockstep(doc, Path(tmp))
    print(f"one cell: {args.robots} robots (each its own process) x {args.obstacles} moving obstacles, lockstep")
    print(f"  processes ready after      {run['ready_s']:8.2f} s")
    print(f"  lockstep                   {run['ticks'] / run['wall_s']:8.1f} ticks/s  "
          f"({run['ticks']} ticks in {run['wall_s']:.1f} s, {1e3 * run['wall_s'] / run['ticks']:.1f} ms/tick)")
    print(f"  whole command              {run['command_s']:8.1f} s")
    print(f"  one workcell decision      paper {dec['paper']:.1f} ms   spacetime {dec['spacetime']:.1f} ms "
          f"(median of {args.decisions})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
