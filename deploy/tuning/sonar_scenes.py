"""Random local scenes around a robot at the origin, for training the Kohonen map.

A scene is wall segments ``(K, 4)`` ``[x1, y1, x2, y2]`` and circles ``(M, 3)`` ``[x, y, r]``
[m] in the robot frame (robot at the origin, heading +x), of one of the kinds in
:data:`KINDS`: open space, walls, inner/outer corners, corridors, doorways, dead ends,
clutter, a single round obstacle, and a corridor or wall with clutter. Every scene keeps at
least ``min_clearance_m`` between the robot rim and any obstacle.

Example:
    rng = np.random.default_rng(0)
    segments, circles = random_scene(rng, robot_radius_m=0.25)
    ranges = add_noise(cast_ring(np.zeros(3), 0.25, spec, segments, circles), spec, rng)
"""

from __future__ import annotations

import math

import numpy as np

from cell.scenario import SonarSpec
from world_sim.sonar import add_noise, cast_ring

__all__ = ["KINDS", "random_readings", "random_scene"]

KINDS = ("open", "wall", "corner", "corridor", "doorway", "dead_end", "clutter", "circle", "mix")
_KIND_P = np.array([0.04, 0.14, 0.16, 0.14, 0.12, 0.16, 0.1, 0.05, 0.09])
_LONG_M = 12.0  # [m] half length of "infinite" walls
_NO_SEG = np.zeros((0, 4))
_NO_CIR = np.zeros((0, 3))


def _line(point: np.ndarray, direction: np.ndarray, t0: float, t1: float) -> np.ndarray:
    """Segment ``point + t * direction`` for ``t`` in ``[t0, t1]`` as a ``(1, 4)`` row."""
    return np.concatenate([point + t0 * direction, point + t1 * direction])[None, :]


def _unit(a: float) -> np.ndarray:
    return np.array([math.cos(a), math.sin(a)])


def _wall(rng: np.random.Generator, lo: float) -> np.ndarray:
    a, d = rng.uniform(-math.pi, math.pi), rng.uniform(lo, 4.5)
    n = _unit(a)
    return _line(d * n, np.array([-n[1], n[0]]), -_LONG_M, _LONG_M)


def _corner(rng: np.random.Generator, lo: float) -> np.ndarray:
    a = rng.uniform(-math.pi, math.pi)
    n1, n2 = _unit(a), _unit(a + math.pi / 2)
    d1, d2 = rng.uniform(lo, 3.5), rng.uniform(lo, 3.5)
    c = d1 * n1 + d2 * n2
    if rng.random() < 0.6:  # inner (room) corner
        return np.vstack([_line(c, -n2, 0.0, _LONG_M), _line(c, -n1, 0.0, _LONG_M)])
    c = rng.uniform(lo, 3.0) * n1 + rng.uniform(-2.0, 2.0) * n2  # outer corner of a block
    return np.vstack([_line(c, n2, 0.0, _LONG_M), _line(c, -n1, -_LONG_M, 0.0)])


def _corridor(rng: np.random.Generator, lo: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    a = rng.uniform(-math.pi, math.pi)
    t, n = _unit(a), _unit(a + math.pi / 2)
    width = rng.uniform(2.0 * lo, 3.0)
    off = rng.uniform(-(0.5 * width - lo), 0.5 * width - lo)
    segs = np.vstack([_line((0.5 * width - off) * n, t, -_LONG_M, _LONG_M),
                      _line(-(0.5 * width + off) * n, t, -_LONG_M, _LONG_M)])
    return segs, t, n * (0.5 * width - off)


def _doorway(rng: np.random.Generator, lo: float) -> np.ndarray:
    a, d = rng.uniform(-math.pi / 2, math.pi / 2), rng.uniform(lo, 4.0)
    n = _unit(a)
    t = np.array([-n[1], n[0]])
    gap, off = rng.uniform(0.6, 1.6), rng.uniform(-1.5, 1.5)
    return np.vstack([_line(d * n, t, -_LONG_M, off - 0.5 * gap),
                      _line(d * n, t, off + 0.5 * gap, _LONG_M)])


def _dead_end(rng: np.random.Generator, lo: float) -> np.ndarray:
    segs, t, side = _corridor(rng, lo)
    n = side / (np.linalg.norm(side) + 1e-12)
    end = rng.uniform(lo, 4.0) * t
    width = 6.0
    return np.vstack([segs, _line(end, n, -width, width)])


def _clutter(rng: np.random.Generator, count: int) -> np.ndarray:
    r = rng.uniform(0.05, 0.35, count)
    ang = rng.uniform(-math.pi, math.pi, count)
    dist = rng.uniform(0.4, 4.5, count)
    return np.column_stack([dist * np.cos(ang), dist * np.sin(ang), r])


def random_scene(
    rng: np.random.Generator, robot_radius_m: float, min_clearance_m: float = 0.03
) -> tuple[np.ndarray, np.ndarray]:
    """Draw one scene; returns ``(segments (K, 4), circles (M, 3))`` [m]."""
    lo = robot_radius_m + min_clearance_m
    while True:
        kind = KINDS[int(rng.choice(len(KINDS), p=_KIND_P))]
        segs, circles = _NO_SEG, _NO_CIR
        if kind == "wall":
            segs = _wall(rng, lo)
        elif kind == "corner":
            segs = _corner(rng, lo)
        elif kind == "corridor":
            segs = _corridor(rng, lo)[0]
        elif kind == "doorway":
            segs = _doorway(rng, lo)
        elif kind == "dead_end":
            segs = _dead_end(rng, lo)
        elif kind == "clutter":
            circles = _clutter(rng, int(rng.integers(2, 13)))
        elif kind == "circle":
            circles = _clutter(rng, 1) * np.array([1.0, 1.0, 4.0])
        elif kind == "mix":
            segs = _corridor(rng, lo)[0] if rng.random() < 0.5 else _wall(rng, lo)
            circles = _clutter(rng, int(rng.integers(1, 6)))
        if _clearance(segs, circles) >= lo:
            return segs, circles


def _clearance(segs: np.ndarray, circles: np.ndarray) -> float:
    """Distance from the origin to the nearest obstacle surface [m]."""
    best = math.inf
    if segs.shape[0]:
        p, q = segs[:, :2], segs[:, 2:]
        e = q - p
        s = np.clip(-(p * e).sum(1) / np.maximum((e * e).sum(1), 1e-12), 0.0, 1.0)
        best = float(np.linalg.norm(p + s[:, None] * e, axis=1).min())
    if circles.shape[0]:
        best = min(best, float((np.linalg.norm(circles[:, :2], axis=1) - circles[:, 2]).min()))
    return best


def random_readings(
    rng: np.random.Generator, count: int, robot_radius_m: float, spec: SonarSpec
) -> np.ndarray:
    """``(count, S)`` noisy readings [m] from random scenes, using the simulator's sonar model.

    Args:
        rng: Seeded generator (scenes and noise).
        count: Number of readings.
        robot_radius_m: Rim radius [m].
        spec: Sonar parameters (the simulator's model is used for casting and noise).
    """
    pose = np.zeros(3)
    out = np.empty((count, spec.count))
    for i in range(count):
        segs, circles = random_scene(rng, robot_radius_m)
        out[i] = add_noise(cast_ring(pose, robot_radius_m, spec, segs, circles), spec, rng)
    return out
