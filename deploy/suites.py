"""Generated scenario suites: ``random-N`` is N seeded scenarios on a ~10 x 10 m floor;
``fms-N`` and ``fms-static-N`` are shop floors (:mod:`deploy.fms_suite`).

Scenario ``i`` depends only on ``i`` (a numpy Generator seeded with ``[SUITE_SEED, i]``), so
``random-50`` is the first 50 of ``random-200`` and every file can be rebuilt. Each has one robot
driving 7-9 m across the floor in a random direction, 1 to 8 moving obstacles aimed to cross its
straight path near the time it gets there (constant velocity, or a waypoint path through the
crossing point, run once or back and forth; some head-on), and sometimes 1-3 boxes of static
clutter beside the path. Every scenario is validated through ``scenario_from_dict`` and written
in file units (degrees) with ``scenario_to_yaml_dict``, so ``deploy run FILE`` replays it.

    paths = write_suite("random-200", Path("runs/sweep"))   # runs/sweep/scenarios/random-0000.yaml ...
    paths = write_suite("fms-static-20", Path("runs/s"))    # runs/s/scenarios/fms-static-0000.yaml ...
    scenario = scenario_from_dict(random_scenario(7))
"""

from __future__ import annotations

import math
import re
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from cell.geometry import time_from_rest_s
from cell.scenario import Scenario, scenario_from_dict, scenario_to_yaml_dict
from deploy.fms_suite import FMS_RE, generate_fms_suite

SUITE_SEED = 20240  # the suite's fixed root seed
SUITE_RE = re.compile(r"^random-(\d+)$")
AREA_M = 10.0  # [m] side of the floor
AREA_SLACK_M = 0.5  # [m] obstacles may start this far outside the floor
PATH_LENGTH_M = (7.0, 9.0)  # [m] robot start -> goal
SPEEDS_MPS = (0.3, 0.5)  # [m/s] robot top speed range
ACCEL_MPS2 = 0.5  # [m/s^2]
TURN_RATE_DEG = 100.0  # [deg/s]
ROBOT_RADIUS_M = 0.25
OBSTACLES = (1, 8)  # inclusive range of moving obstacles
OBSTACLE_SPEED_MPS = (0.15, 0.5)
OBSTACLE_RADIUS_M = (0.2, 0.4)
MIN_OBSTACLE_SPEED_MPS = 0.1
CROSS_AT = (0.2, 0.8)  # fraction of the straight path where an obstacle crosses it
MEET_JITTER_S = 1.0  # [s] std of the obstacle's arrival at the crossing vs the robot's
HEAD_ON_P = 0.15  # probability an obstacle comes straight down the path
WAYPOINT_P = 0.4  # probability of a waypoint path instead of constant velocity
CLUTTER_P = 0.4  # probability of static clutter
START_CLEAR_M = 1.2  # [m] obstacles start at least this far from the robot's start
GOAL_CLEAR_M = 0.8  # [m] ... and from its goal
TRIES = 200  # placement attempts per obstacle before giving up on it
DIGITS = 3  # rounding of generated lengths [m] and speeds [m/s]


def is_suite(name: str) -> bool:
    """Whether ``name`` names a generated suite (``random-N``, ``fms-N``, ``fms-static-N``)."""
    return SUITE_RE.match(name) is not None or FMS_RE.match(name) is not None


def suite_size(name: str) -> int:
    """N of ``random-N``; raises ValueError for anything else."""
    m = SUITE_RE.match(name)
    if m is None or int(m.group(1)) < 1:
        raise ValueError(f"suite {name!r}: expected random-N with N >= 1")
    return int(m.group(1))


def _r(x: float) -> float:
    return round(float(x), DIGITS)


def _in_area(p: np.ndarray) -> bool:
    return bool(np.all(p >= -AREA_SLACK_M) and np.all(p <= AREA_M + AREA_SLACK_M))


def _rot(u: np.ndarray, angle_rad: float) -> np.ndarray:
    c, s = math.cos(angle_rad), math.sin(angle_rad)
    return np.array([c * u[0] - s * u[1], s * u[0] + c * u[1]])


def _obstacle(rng: np.random.Generator, j: int, start: np.ndarray, goal: np.ndarray, v_max: float,
              placed: list[tuple[np.ndarray, float]]) -> dict[str, Any] | None:
    """One moving obstacle aimed at the robot's straight path, or None if none fits."""
    d = float(np.linalg.norm(goal - start))
    u = (goal - start) / d
    for _ in range(TRIES):
        s = rng.uniform(*CROSS_AT)
        cross = start + s * d * u
        t_meet = max(2.0, time_from_rest_s(s * d, v_max, ACCEL_MPS2) + rng.normal(0.0, MEET_JITTER_S))
        if rng.random() < HEAD_ON_P:
            w = _rot(u, math.pi + math.radians(rng.uniform(-10, 10)))
        else:
            w = _rot(u, math.radians(rng.uniform(30, 150)) * rng.choice((-1.0, 1.0)))
        speed = rng.uniform(*OBSTACLE_SPEED_MPS)
        radius = rng.uniform(*OBSTACLE_RADIUS_M)
        p0 = cross - w * speed * t_meet
        if not _in_area(p0):  # slow it down so that it starts on the floor
            lo, hi = 0.0, speed
            for _ in range(30):
                mid = 0.5 * (lo + hi)
                lo, hi = (mid, hi) if _in_area(cross - w * mid * t_meet) else (lo, mid)
            speed, p0 = lo, cross - w * lo * t_meet
        if speed < MIN_OBSTACLE_SPEED_MPS:
            continue
        if np.linalg.norm(p0 - start) < START_CLEAR_M + radius or np.linalg.norm(p0 - goal) < GOAL_CLEAR_M + radius:
            continue
        if any(np.linalg.norm(p0 - q) < radius + rq + 0.2 for q, rq in placed):
            continue
        placed.append((p0, radius))
        row: dict[str, Any] = {"id": f"obs{j + 1}"}
        if rng.random() < WAYPOINT_P:
            beyond = cross + _rot(w, math.radians(rng.uniform(-30, 30))) * rng.uniform(1.5, 4.0)
            row["waypoints"] = [[_r(p0[0]), _r(p0[1])], [_r(cross[0]), _r(cross[1])], [_r(beyond[0]), _r(beyond[1])]]
            row["repeat"] = str(rng.choice(("once", "patrol")))
        else:
            row["start"] = [_r(p0[0]), _r(p0[1])]
            row["heading"] = round(math.degrees(math.atan2(w[1], w[0])) % 360.0, 2)
        row["speed"] = _r(speed)
        row["radius"] = _r(radius)
        return row
    return None


def _clutter(rng: np.random.Generator, start: np.ndarray, goal: np.ndarray) -> list[list[list[float]]]:
    """1-3 boxes (closed polygons) beside the straight path, not on it."""
    d = float(np.linalg.norm(goal - start))
    u = (goal - start) / d
    n = np.array([-u[1], u[0]])
    boxes = []
    for _ in range(int(rng.integers(1, 4))):
        half_w, half_l = rng.uniform(0.15, 0.4), rng.uniform(0.15, 0.4)
        offset = rng.uniform(0.9, 2.0) + math.hypot(half_w, half_l)
        c = start + rng.uniform(0.15, 0.85) * d * u + rng.choice((-1.0, 1.0)) * offset * n
        corners = [c + a * half_l * u + b * half_w * n for a, b in ((-1, -1), (1, -1), (1, 1), (-1, 1), (-1, -1))]
        boxes.append([[_r(p[0]), _r(p[1])] for p in corners])
    return boxes


def random_scenario(index: int, root_seed: int = SUITE_SEED) -> dict[str, Any]:
    """Scenario ``index`` of the random suite in file units (metres, degrees, seconds)."""
    rng = np.random.default_rng([root_seed, index])
    d = rng.uniform(*PATH_LENGTH_M)
    angle = rng.uniform(0.0, 2 * math.pi)
    u = np.array([math.cos(angle), math.sin(angle)])
    centre = np.full(2, AREA_M / 2) + rng.uniform(-0.5, 0.5, size=2)
    start = np.array([_r(v) for v in centre - 0.5 * d * u])
    goal = np.array([_r(v) for v in centre + 0.5 * d * u])
    v_max = _r(rng.uniform(*SPEEDS_MPS))
    n_obs = int(rng.integers(OBSTACLES[0], OBSTACLES[1] + 1))
    placed: list[tuple[np.ndarray, float]] = []
    obstacles = [o for j in range(n_obs) if (o := _obstacle(rng, j, start, goal, v_max, placed)) is not None]
    walls = _clutter(rng, start, goal) if rng.random() < CLUTTER_P else []
    lower_bound = float(np.linalg.norm(goal - start)) / v_max
    return {
        "version": 1,
        "name": f"random-{index:04d}",
        "description": (f"Generated (suite seed {root_seed}, index {index}): {len(obstacles)} moving "
                        f"obstacle(s) crossing a {d:.1f} m path" + (f", {len(walls)} box(es) of clutter" if walls else "")),
        "dt": 0.1,
        "duration": float(math.ceil(3 * lower_bound + 10)),
        "seed": index,
        "goal_tolerance": 0.15,
        "robots": [{"id": "amr1", "start": start.tolist(), "heading": round(math.degrees(angle) % 360.0, 2),
                    "goal": goal.tolist(), "max_speed": v_max, "max_turn_rate": TURN_RATE_DEG,
                    "max_accel": ACCEL_MPS2, "radius": ROBOT_RADIUS_M}],
        "obstacles": obstacles,
        "walls": walls,
    }


def generate_suite(name: str) -> list[Scenario]:
    """The validated scenarios of suite ``name`` (``random-N``, ``fms-N``, ``fms-static-N``)."""
    if FMS_RE.match(name):
        return generate_fms_suite(name)
    return [scenario_from_dict(random_scenario(i), source=f"{name}[{i}]") for i in range(suite_size(name))]


def write_suite(name: str, out_dir: str | Path) -> list[Path]:
    """Write suite ``name`` as ``out_dir/scenarios/<name-prefix>-0000.yaml`` ...; returns the paths.

    An existing file with the same content is left alone, so a resumed sweep sees the same files.
    """
    folder = Path(out_dir) / "scenarios"
    folder.mkdir(parents=True, exist_ok=True)
    paths = []
    for scenario in generate_suite(name):
        path = folder / f"{scenario.name}.yaml"
        text = (f"# {scenario.description}\n# Replay: python -m deploy run {path}\n"
                + yaml.safe_dump(scenario_to_yaml_dict(scenario), sort_keys=False, default_flow_style=None))
        if not path.exists() or path.read_text() != text:
            path.write_text(text)
        paths.append(path)
    return paths
