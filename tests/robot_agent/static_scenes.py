"""Static test scenes not shipped with world_sim: U traps, doors, zigzags, post rooms.

Each builder returns a scenario dict in file units (m, deg, s) for
``cell.scenario.scenario_from_dict``; :func:`generated_scenes` draws them reproducibly
from one seed with these ranges (uniform; every opening is at least ``MIN_OPENING_M`` for the
0.5 m robot):

* ``u``: cup width 1.5-3.0 m, depth 1.0-2.0 m, lateral offset -0.6..0.6 m (the sides are
  4+ m from the boundary walls);
* ``door``: door width 1.2-1.6 m, its centre -2.5..2.5 m off the straight line;
* ``zigzag``: gap 1.2-1.8 m, 2-4 baffles, 1.8-2.5 m apart;
* ``posts``: 6-12 square posts (half size 0.15-0.3 m) with at least 1.2 m between any two
  posts and between a post and a wall, and 1.0 m clear around start and goal.

Example:
    scenes = generated_scenes(per_kind=5, seed=0)   # {name: scenario dict}
    scenario = scenario_from_dict(u_trap(width=2.0, depth=1.5, offset=0.3))
"""

from __future__ import annotations

import math

import numpy as np

MIN_OPENING_M = 1.2  # [m] narrowest opening in any generated scene (robot diameter 0.5 m)
_END_CLEAR_M = 1.0  # [m] post centres keep this (+ their half diagonal) from start and goal
_PLACE_TRIES = 2000  # post placement attempts before a room is left with fewer posts
_SQRT2 = math.sqrt(2.0)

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
    """A room with square posts at random places: >= MIN_OPENING_M between any two posts
    (corner to corner, conservatively) and between a post and a wall; start and goal clear."""
    rng = np.random.default_rng(seed)
    start, goal = (0.0, 0.0), (0.0, size)
    x_lo, x_hi, y_lo, y_hi = -3.5, 3.5, -1.0, size + 1.0
    walls = [_box(x_lo, y_lo, x_hi, y_hi)]
    placed: list[tuple[float, float, float]] = []  # (x, y, half size)
    for _ in range(_PLACE_TRIES):
        if len(placed) == count:
            break
        h = float(rng.uniform(0.15, 0.3))
        edge = MIN_OPENING_M + h
        c = (float(rng.uniform(x_lo + edge, x_hi - edge)),
             float(rng.uniform(y_lo + edge, y_hi - edge)))
        if min(math.hypot(c[0] - p[0], c[1] - p[1]) for p in (start, goal)) < _END_CLEAR_M + h * _SQRT2:
            continue
        if any(math.hypot(c[0] - p[0], c[1] - p[1]) < MIN_OPENING_M + (h + p[2]) * _SQRT2
               for p in placed):
            continue
        placed.append((c[0], c[1], h))
        walls.append(_box(c[0] - h, c[1] - h, c[0] + h, c[1] + h))
    return _scene(f"posts_{seed}_{len(placed)}", start, 90.0, goal, walls)


def generated_scenes(per_kind: int = 5, seed: int = 0) -> dict[str, dict]:
    """``per_kind`` scenes of each kind (u, door, zigzag, posts), all from one seeded generator."""
    rng = np.random.default_rng(seed)
    out: dict[str, dict] = {}
    for i in range(per_kind):
        out[f"u_{i}"] = u_trap(round(float(rng.uniform(1.5, 3.0)), 2),
                               round(float(rng.uniform(1.0, 2.0)), 2),
                               round(float(rng.uniform(-0.6, 0.6)), 2))
        out[f"door_{i}"] = door(round(float(rng.uniform(-2.5, 2.5)), 2),
                                round(float(rng.uniform(MIN_OPENING_M, 1.6)), 2))
        out[f"zigzag_{i}"] = zigzag(round(float(rng.uniform(MIN_OPENING_M, 1.8)), 2),
                                    int(rng.integers(2, 5)), round(float(rng.uniform(1.8, 2.5)), 2))
        out[f"posts_{i}"] = posts(int(rng.integers(0, 2**31)), int(rng.integers(6, 13)))
    return out
