"""Time plan_route on a factory-sized layout: 10 machine blocks and 20 wall segments.

    PYTHONPATH=. .venv/bin/python benchmarks/bench_routing.py [--n 200]

"cold" builds the visibility graph of a fresh layout and plans one route (the first plan of a
run); "warm" plans on a layout whose graph is cached (every later route of that clearance).
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from shapely.geometry import Point

from cell.routing import Layout, plan_route

RADIUS_M = 0.35  # [m]


def factory_layout() -> Layout:
    """A 30 m x 16 m hall: two rows of five machines, a perimeter and partition walls."""
    machines = [[(x, y), (x + 3.0, y), (x + 3.0, y + 2.0), (x, y + 2.0)]
                for x in (3.0, 8.5, 14.0, 19.5, 25.0)[:5] for y in (3.0, 10.0)]
    walls = [[(0.0, 0.0), (30.0, 0.0), (30.0, 16.0), (0.0, 16.0), (0.0, 0.0)]]  # 4 segments
    for x in (7.0, 12.5, 18.0, 23.5):  # 8 partition stubs from the outer walls
        walls += [[(x, 0.0), (x, 2.0)], [(x, 16.0), (x, 14.0)]]
    walls += [[(2.0, 7.0), (6.0, 7.0), (6.0, 8.0)], [(24.0, 7.0), (28.0, 7.0), (28.0, 8.0)]]  # 4
    walls += [[(12.0, 7.5), (18.0, 7.5)], [(15.0, 6.5), (15.0, 9.0)], [(9.0, 8.5), (10.5, 8.5)],
              [(20.0, 6.5), (21.5, 6.5)]]  # 4
    return Layout.from_geometry(walls, machines)


def _free_points(layout: Layout, n: int, rng: np.random.Generator) -> np.ndarray:
    out = []
    while len(out) < n:
        p = rng.uniform((0.5, 0.5), (29.5, 15.5))
        if layout.obstacles.distance(Point(p)) > RADIUS_M + 0.2:
            out.append(p)
    return np.array(out)


def main(n: int) -> None:
    rng = np.random.default_rng(0)
    layout = factory_layout()
    segs = sum(len(w.coords) - 1 for w in layout.walls)
    pts = _free_points(layout, 2 * n, rng).reshape(n, 2, 2)
    cold, warm, lengths = np.empty(n), np.empty(n), []
    for k, (a, b) in enumerate(pts):
        fresh = factory_layout()
        t0 = time.perf_counter()
        plan_route(fresh, a, b, RADIUS_M)
        cold[k] = time.perf_counter() - t0
        t0 = time.perf_counter()
        route = plan_route(layout, a, b, RADIUS_M)
        warm[k] = time.perf_counter() - t0
        lengths.append(len(route.waypoints))
    vis = layout.visibility(RADIUS_M + route.margin_m)
    print(f"layout: {len(layout.machines)} machines, {segs} wall segments; graph "
          f"{vis.graph.number_of_nodes()} nodes, {vis.graph.number_of_edges()} edges")
    for name, t in (("cold (graph + route)", cold), ("warm (route, graph cached)", warm)):
        print(f"{name}: median {np.median(t) * 1e3:.2f} ms, p95 {np.percentile(t, 95) * 1e3:.2f} ms, "
              f"max {t.max() * 1e3:.2f} ms over {n}")
    print(f"waypoints per route: median {np.median(lengths):.0f}, max {max(lengths)}")


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--n", type=int, default=200)
    main(ap.parse_args().n)
