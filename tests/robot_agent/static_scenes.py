"""Static test scenes not shipped with world_sim: U traps, doors, zigzags, posts.

Each builder returns a scenario dict in file units (m, deg, s) for
``world_sim.scenario.scenario_from_dict``.

Example:
    scenario = scenario_from_dict(u_trap(width=2.0, depth=1.5, offset=0.3))
"""

from __future__ import annotations

import numpy as np

ROBOT = {"max_speed": 0.3, "max_turn_rate": 100, "max_accel": 0.5, "radius": 0.25}


def _scene(name: str, start, heading: float, goal, walls, duration: float = 120.0) -> dict:
    return {
        "version": 1, "name": name, "dt": 0.1, "duration": duration, "seed": 0,
        "goal_tolerance": 0.15,
        "robots": [{"id": "amr1", "start": list(start), "heading": heading, "goal": list(goal),
                    **ROBOT}],
        "walls": [[list(p) for p in w] for w in walls],
    }  # fmt: skip


def _box(x0: float, y0: float, x1: float, y1: float) -> list:
    return [(x0, y0), (x1, y0), (x1, y1), (x0, y1), (x0, y0)]


def u_trap(width: float = 2.0, depth: float = 1.5, offset: float = 0.0, y0: float = 3.0) -> dict:
    """A U opening towards the robot, between it and the goal straight behind."""
    half = 0.5 * width
    u = [(offset - half, y0), (offset - half, y0 + depth), (offset + half, y0 + depth),
         (offset + half, y0)]
    return _scene(f"u_{width}_{depth}_{offset}", (0.0, 0.0), 90.0, (0.0, y0 + depth + 2.5),
                  [u, _box(-6.0, -1.5, 6.0, y0 + depth + 4.0)])


def door(offset: float = 0.8, door_width: float = 1.0, wall_y: float = 3.5) -> dict:
    """A room split by a wall with one door off the straight line."""
    half = 0.5 * door_width
    walls = [_box(-4.0, -1.0, 4.0, 8.0), [(-4.0, wall_y), (offset - half, wall_y)],
             [(offset + half, wall_y), (4.0, wall_y)]]
    return _scene(f"door_{offset}_{door_width}", (0.0, 0.5), 90.0, (0.0, 6.5), walls)


def zigzag(gap: float = 1.4, baffles: int = 3, spacing: float = 2.0) -> dict:
    """A 3 m wide corridor with baffles alternately from the left and right wall."""
    walls = [[(-1.5, -1.0), (-1.5, spacing * (baffles + 1))],
             [(1.5, -1.0), (1.5, spacing * (baffles + 1))],
             [(-1.5, -1.0), (1.5, -1.0)], [(-1.5, spacing * (baffles + 1)),
                                            (1.5, spacing * (baffles + 1))]]
    for i in range(baffles):
        y = spacing * (i + 1)
        walls.append([(-1.5, y), (1.5 - gap, y)] if i % 2 == 0 else [(-1.5 + gap, y), (1.5, y)])
    return _scene(f"zigzag_{gap}_{baffles}", (0.0, 0.0), 90.0,
                  (0.0, spacing * (baffles + 1) - 0.8), walls, duration=150.0)


def posts(seed: int = 0, count: int = 10, size: float = 7.0) -> dict:
    """A room with square posts at random places, kept clear of start and goal."""
    rng = np.random.default_rng(seed)
    start, goal = (0.0, 0.0), (0.0, size)
    walls = [_box(-3.5, -1.0, 3.5, size + 1.0)]
    placed: list[tuple[float, float]] = []
    while len(placed) < count:
        c = (float(rng.uniform(-3.0, 3.0)), float(rng.uniform(0.8, size - 0.8)))
        if min(np.hypot(c[0] - p[0], c[1] - p[1]) for p in [start, goal, *placed]) < 1.3:
            continue
        placed.append(c)
        h = float(rng.uniform(0.15, 0.3))
        walls.append(_box(c[0] - h, c[1] - h, c[0] + h, c[1] + h))
    return _scene(f"posts_{seed}", start, 90.0, goal, walls)
