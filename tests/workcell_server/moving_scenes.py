"""Moving-obstacle test scenes not shipped with world_sim, drawn reproducibly from a seed.

Every scene is a scenario dict in file units (m, deg, s) for
``cell.scenario.scenario_from_dict``. The robot drives a straight path from (0, 0) along
+x (except ``patrol``, a corridor like ``patrol_corridor``); each obstacle is aimed at a
*meeting point* on that path and timed to arrive there within ``MEET_SLACK_S`` of the robot
(as if the robot drove straight on at full speed), so every obstacle is a real conflict that
the robot must avoid. Parameter ranges (all uniform):

* robot: max speed 0.3 or 0.4 m/s, path length 9-11 m, radius 0.25 m;
* obstacles: speed 0.15-0.4 m/s (never faster than the robot), radius 0.2-0.35 m, starting
  at least 1.5 m from the robot's start; meeting point 30-80 % along the path;
* ``head_on``: one obstacle coming down the path, heading 180 +- 15 deg, meeting point up to
  0.3 m off the path;
* ``crossing``: 1-3 obstacles crossing from random sides at 60-120 deg to the path, meeting
  points at least 2 m apart;
* ``both_sides``: two crossers, one from each side, meeting points at least 2.5 m apart;
* ``table1_like``: four obstacles aimed at the path from ahead and both sides (heading 120-240
  deg), like the paper's Table I;
* ``patrol``: a 2.8-3.4 m wide, 12 m long corridor; an AGV (radius 0.3 m, 0.2-0.35 m/s)
  patrols along it 0-0.4 m off the centre line, leaving a lane of at least 1.3 m on one side.

Example:
    scenes = moving_scenes(per_kind=4, seed=0)      # {name: scenario dict}
    scenario = scenario_from_dict(scenes["head_on_0"], "head_on_0")
"""

from __future__ import annotations

import math

import numpy as np

KINDS = ("head_on", "crossing", "both_sides", "table1_like", "patrol")
MEET_SLACK_S = 1.5  # [s] obstacle arrival at the meeting point within this of the robot's
START_GAP_M = 1.5  # [m] least distance of an obstacle's start from the robot's start
ACCEL_LAG_S = 0.4  # [s] time the robot loses accelerating to full speed


def _robot(goal: tuple[float, float], speed: float, start=(0.0, 0.0), heading=0.0) -> dict:
    return {"id": "amr1", "start": list(start), "heading": heading, "goal": list(goal),
            "max_speed": speed, "max_turn_rate": 100, "max_accel": 0.5, "radius": 0.25}


def _scene(name: str, robot: dict, obstacles: list[dict], walls: list | None = None,
           path_m: float = 10.0) -> dict:
    duration = round(3.0 * path_m / robot["max_speed"] + 10.0)
    return {"version": 1, "name": name, "dt": 0.1, "duration": duration, "seed": 0,
            "goal_tolerance": 0.15, "robots": [robot], "obstacles": obstacles,
            "walls": walls or []}


def _aimed(rng: np.random.Generator, oid: str, meet_x: float, meet_y: float, heading_deg: float,
           v_robot: float) -> dict | None:
    """An obstacle that reaches (meet_x, meet_y) near when the robot does; None if too close."""
    speed = float(rng.uniform(0.15, min(0.4, v_robot)))
    t_meet = meet_x / v_robot + ACCEL_LAG_S + float(rng.uniform(-MEET_SLACK_S, MEET_SLACK_S))
    h = math.radians(heading_deg)
    sx, sy = meet_x - speed * t_meet * math.cos(h), meet_y - speed * t_meet * math.sin(h)
    if math.hypot(sx, sy) < START_GAP_M:
        return None
    return {"id": oid, "start": [round(sx, 3), round(sy, 3)], "heading": round(heading_deg, 2),
            "speed": round(speed, 3), "radius": round(float(rng.uniform(0.2, 0.35)), 3)}


def _spread(rng: np.random.Generator, n: int, lo: float, hi: float, gap: float) -> list[float]:
    while True:
        xs = sorted(float(x) for x in rng.uniform(lo, hi, n))
        if all(b - a >= gap for a, b in zip(xs, xs[1:], strict=False)):
            return xs


def _open_scene(rng: np.random.Generator, kind: str, name: str) -> dict:
    v = float(rng.choice([0.3, 0.4]))
    length = float(rng.uniform(9.0, 11.0))
    while True:
        if kind == "head_on":
            specs = [(float(rng.uniform(0.3, 0.8)) * length, float(rng.uniform(-0.3, 0.3)),
                      180.0 + float(rng.uniform(-15.0, 15.0)))]
        elif kind == "crossing":
            n = int(rng.integers(1, 4))
            xs = _spread(rng, n, 0.3 * length, 0.8 * length, 2.0)
            specs = [(x, 0.0, float(rng.choice([1.0, -1.0])) * float(rng.uniform(60.0, 120.0)))
                     for x in xs]
        elif kind == "both_sides":
            xs = _spread(rng, 2, 0.3 * length, 0.8 * length, 2.5)
            side = float(rng.choice([1.0, -1.0]))
            specs = [(x, 0.0, s * float(rng.uniform(60.0, 120.0)))
                     for x, s in zip(xs, (side, -side), strict=True)]
        else:  # table1_like
            xs = rng.uniform(0.3 * length, 0.8 * length, 4)
            specs = [(float(x), 0.0, float(rng.uniform(120.0, 240.0))) for x in xs]
        obstacles = [_aimed(rng, f"obs{i + 1}", x, y, h, v) for i, (x, y, h) in enumerate(specs)]
        if all(o is not None for o in obstacles):
            return _scene(name, _robot((round(length, 3), 0.0), v), obstacles, path_m=length)


def _patrol(rng: np.random.Generator, name: str) -> dict:
    width = float(rng.uniform(2.8, 3.4))
    v = float(rng.choice([0.3, 0.4]))
    while True:
        off = float(rng.uniform(-0.4, 0.4))
        lane_y = 0.5 * width + off
        if max(width - lane_y, lane_y) - 0.3 >= 1.3:
            break
    y = round(0.5 * width, 3)
    agv = {"id": "agv", "waypoints": [[10.0, round(lane_y, 3)], [2.0, round(lane_y, 3)]],
           "repeat": "patrol", "speed": round(float(rng.uniform(0.2, 0.35)), 3), "radius": 0.3}
    walls = [[[0, 0], [12, 0], [12, round(width, 3)], [0, round(width, 3)], [0, 0]]]
    return _scene(name, _robot((11.2, y), v, start=(0.8, y)), [agv], walls, path_m=10.4)


def moving_scenes(per_kind: int = 4, seed: int = 0, kinds: tuple[str, ...] = KINDS) -> dict[str, dict]:
    """``per_kind`` scenes of every kind, drawn from one generator seeded with ``seed``."""
    rng = np.random.default_rng(seed)
    out = {}
    for kind in kinds:
        for i in range(per_kind):
            name = f"{kind}_{i}"
            out[name] = _patrol(rng, name) if kind == "patrol" else _open_scene(rng, kind, name)
    return out
