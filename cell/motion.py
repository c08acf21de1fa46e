"""Moving obstacle motion, closed-form in time (no accumulated integration error).

An obstacle moves at constant velocity from ``start`` along ``heading``, or at constant speed
along a waypoint polyline with ``repeat`` ``once`` (stop at the last waypoint), ``loop``
(straight back to the first waypoint and round again) or ``patrol`` (back and forth).

Example:
    x, y, vx, vy = obstacle_state(spec, 12.5)
    states = obstacle_states(specs, 12.5)  # (N, 4) [x, y, vx, vy]
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from functools import lru_cache

import numpy as np

from cell.scenario import ObstacleSpec

__all__ = ["obstacle_state", "obstacle_states", "traversal"]


@lru_cache(maxsize=256)
def traversal(spec: ObstacleSpec) -> tuple[np.ndarray, np.ndarray, float]:
    """The polyline a waypoint obstacle traverses in one cycle, by arc length.

    ``loop`` closes back to the first waypoint; ``patrol`` goes to the last waypoint and back.
    The arrays are cached and shared, so they are read-only.

    Args:
        spec: Obstacle with ``waypoints``.

    Returns:
        Points ``(P, 2)`` [m], cumulative arc length ``(P,)`` [m] and cycle length [m].
    """
    pts = np.asarray(spec.waypoints, dtype=np.float64)
    if spec.repeat == "loop":
        pts = np.vstack((pts, pts[:1]))
    elif spec.repeat == "patrol":
        pts = np.vstack((pts, pts[-2::-1]))
    seg_len = np.hypot(*np.diff(pts, axis=0).T)
    cum = np.concatenate(([0.0], np.cumsum(seg_len)))
    pts.flags.writeable = False
    cum.flags.writeable = False
    return pts, cum, float(cum[-1])


def obstacle_state(spec: ObstacleSpec, t_s: float) -> tuple[float, float, float, float]:
    """Position and velocity of one obstacle at time ``t_s``.

    Args:
        spec: Obstacle description (SI).
        t_s: Time since start [s], >= 0.

    Returns:
        ``(x, y, vx, vy)`` [m, m, m/s, m/s].
    """
    if spec.waypoints is None:
        assert spec.start is not None and spec.heading_rad is not None
        vx = spec.speed_mps * math.cos(spec.heading_rad)
        vy = spec.speed_mps * math.sin(spec.heading_rad)
        return spec.start[0] + vx * t_s, spec.start[1] + vy * t_s, vx, vy
    pts, cum, total = traversal(spec)
    s = spec.speed_mps * max(t_s, 0.0)  # [m] distance travelled
    if total <= 0.0:
        return float(pts[0, 0]), float(pts[0, 1]), 0.0, 0.0
    if spec.repeat == "once":
        if s >= total:
            return float(pts[-1, 0]), float(pts[-1, 1]), 0.0, 0.0
    else:
        s = math.fmod(s, total)
    # Segment i holds cum[i] <= s < cum[i + 1]; zero-length segments are skipped.
    i = int(np.searchsorted(cum, s, side="right")) - 1
    i = min(max(i, 0), len(cum) - 2)
    a, b = pts[i], pts[i + 1]
    length = cum[i + 1] - cum[i]
    if length <= 0.0:  # only a repeated last waypoint can land here
        return float(a[0]), float(a[1]), 0.0, 0.0
    u = (s - cum[i]) / length
    ux, uy = (b[0] - a[0]) / length, (b[1] - a[1]) / length
    x = a[0] + u * (b[0] - a[0])
    y = a[1] + u * (b[1] - a[1])
    return float(x), float(y), float(spec.speed_mps * ux), float(spec.speed_mps * uy)


def obstacle_states(specs: Sequence[ObstacleSpec], t_s: float) -> np.ndarray:
    """States of several obstacles at ``t_s`` as an ``(N, 4)`` array ``[x, y, vx, vy]``."""
    out = np.zeros((len(specs), 4))
    for j, spec in enumerate(specs):
        out[j] = obstacle_state(spec, t_s)
    return out
