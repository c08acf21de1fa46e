"""Benchmark: one decide() of the paper's planner and of the space-time one for R robots x M movers
(not a test).

Robots and movers are placed at random (seeded) in a square whose side grows with sqrt(R),
movers biased to lie near robots and head towards them, so most robots trigger a search.
Prints the median wall time [ms] per decide() for 1x5, 10x50 and 50x200 side by side (the space-time
planner on an open floor, its routes the straight line to each goal), and then one space-time
decision that needs the escape search (a cart overtaking in a narrow aisle with a side bay), with
and without it.

    /tmp/venv/bin/python benchmarks/bench_workcell.py
    /tmp/venv/bin/python benchmarks/bench_workcell.py --repeats 50 --horizon 3
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np

from workcell_server.config import load_workcell_config
from workcell_server.planner import WorkcellPlanner
from workcell_server.spacetime import SpacetimeConfig, SpacetimePlanner
from workcell_server.views import MoverView, RobotView

DT_S = 0.1  # [s]
ARRIVAL_M = 0.15  # [m] a robot within this of its goal is done, as the workcell sets it for a run without jobs
SIZES = ((1, 5), (10, 50), (50, 200))


def make_views(n_robots: int, n_movers: int, seed: int) -> tuple[list, list]:
    """Seeded random robots and movers; each mover starts 1-3 m from a robot, closing in."""
    rng = np.random.default_rng(seed)
    side_m = 10.0 * math.sqrt(n_robots)
    robots = []
    for k in range(n_robots):
        x, y = rng.uniform(0, side_m, size=2)
        th = rng.uniform(-math.pi, math.pi)
        robots.append(
            RobotView(id=f"r{k}", t_s=0.0, x=x, y=y, theta=th, v=rng.uniform(0.1, 0.3),
                      omega=rng.uniform(-0.3, 0.3), goal=(x + 5 * math.cos(th), y + 5 * math.sin(th)),
                      max_speed_mps=0.3, max_turn_rate_radps=math.radians(100), max_accel_mps2=0.5,
                      radius_m=0.25)
        )
    movers = []
    for k in range(n_movers):
        host = robots[k % n_robots]
        bearing = rng.uniform(-math.pi, math.pi)
        dist = rng.uniform(1.0, 3.0)
        x, y = host.x + dist * math.cos(bearing), host.y + dist * math.sin(bearing)
        head = bearing + math.pi + rng.normal(0.0, 0.4)  # roughly towards the host robot
        s = rng.uniform(0.1, 0.4)
        movers.append(MoverView(id=f"m{k}", t_s=0.0, x=x, y=y, vx=s * math.cos(head), vy=s * math.sin(head),
                                radius_m=0.25))
    return robots, movers


def bench(
    n_robots: int, n_movers: int, repeats: int, horizon: int, prune: bool
) -> tuple[float, int]:
    """Median decide() time [ms] and the number of robots that triggered a search."""
    cfg = load_workcell_config().model_copy(update={"horizon": horizon})
    planner = WorkcellPlanner(cfg, DT_S, prune=prune)
    robots, movers = make_views(n_robots, n_movers, seed=n_robots * 1000 + n_movers)
    return _median_ms(planner, robots, movers, repeats)


def _median_ms(planner, robots: list, movers: list, repeats: int) -> tuple[float, int]:
    """Median decide() time [ms] over ``repeats`` calls after a warm-up, and the robots advised."""
    triggered = sum(d.triggered for d in planner.decide(robots, movers, 0.0))  # warm-up
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        planner.decide(robots, movers, 0.0)
        times.append(time.perf_counter() - t0)
    return 1e3 * float(np.median(times)), triggered


def bench_spacetime(n_robots: int, n_movers: int, repeats: int) -> tuple[float, int]:
    """Median SpacetimePlanner.decide() time [ms] and the robots it advised."""
    planner = SpacetimePlanner(load_workcell_config(), DT_S, SpacetimeConfig(), arrival_m=ARRIVAL_M)
    robots, movers = make_views(n_robots, n_movers, seed=n_robots * 1000 + n_movers)
    return _median_ms(planner, robots, movers, repeats)


def bench_escape(repeats: int) -> tuple[float, float, float]:
    """One robot caught by a faster cart in a 1.1 m aisle with a side bay: median decide() [ms]
    with the escape search, without it, and the first call (its floor grid and goal field)."""
    from cell.routing import Layout
    from cell.scenario import ObstacleSpec
    from workcell_server.routes import RobotSituation, RouteManager

    layout = Layout.from_geometry(walls=[
        [(-4.0, -0.55), (12.0, -0.55)], [(-4.0, 0.55), (1.5, 0.55), (1.5, 2.2), (2.7, 2.2), (2.7, 0.55), (12.0, 0.55)]])
    cart = ObstacleSpec(id="cart", radius_m=0.3, speed_mps=0.8, waypoints=((-2.0, 0.0), (12.0, 0.0)), route_known=True)
    robot = RobotView(id="amr1", t_s=0.0, x=1.0, y=0.0, theta=0.0, v=0.4, omega=0.0, goal=(10.0, 0.0),
                      max_speed_mps=0.4, max_turn_rate_radps=math.radians(100), max_accel_mps2=0.5, radius_m=0.25)
    mover = MoverView(id="cart", t_s=0.0, x=-2.0, y=0.0, vx=0.8, vy=0.0, radius_m=0.3)
    out = []
    for escape in (True, False):
        routes = RouteManager(layout)
        routes.update(0.0, [RobotSituation(id="amr1", t_s=0.0, x=1.0, y=0.0, goal=(10.0, 0.0), radius_m=0.25,
                                           max_speed_mps=0.4, route_version=0, advised=False, done=False)])
        planner = SpacetimePlanner(load_workcell_config(), DT_S, SpacetimeConfig(escape=escape), routes,
                                   {"cart": cart}, arrival_m=ARRIVAL_M)
        t0 = time.perf_counter()
        planner.decide([robot], [mover], 0.0)
        first = 1e3 * (time.perf_counter() - t0)
        out.append(_median_ms(planner, [robot], [mover], repeats)[0])
        if escape:
            assert planner.escapes, "the escape scene did not need the escape search"
            first_escape = first
    return out[0], out[1], first_escape


def main(repeats: int, horizon: int) -> None:
    cfg = load_workcell_config()
    print(f"decide() median over {repeats} runs, grid {cfg.speed_grid_size}x"
          f"{cfg.turn_grid_size}, horizon {horizon}")
    print(f"{'robots x movers':>16} {'triggered':>10} {'ms (pruned)':>12} {'ms (all)':>9} "
          f"{'ratio':>6} {'space-time advised':>19} {'ms':>7}")
    for n_r, n_m in SIZES:
        ms, trig = bench(n_r, n_m, repeats, horizon, prune=True)
        ms_all, _ = bench(n_r, n_m, repeats, horizon, prune=False)
        ms_st, adv = bench_spacetime(n_r, n_m, repeats)
        print(f"{f'{n_r} x {n_m}':>16} {f'{trig}/{n_r}':>10} {ms:12.2f} {ms_all:9.2f} "
              f"{ms_all / ms:6.1f} {f'{adv}/{n_r}':>19} {ms_st:7.2f}")
    ms_esc, ms_no, first = bench_escape(repeats)
    print(f"space-time, a decision that needs the escape search (1 x 1, aisle with a side bay): "
          f"{ms_esc:.2f} ms with it, {ms_no:.2f} ms without (first call, floor grid and goal field: {first:.1f} ms)")


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=30)
    parser.add_argument("--horizon", type=int, default=1)
    args = parser.parse_args()
    main(args.repeats, args.horizon)
