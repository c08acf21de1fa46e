"""Polylines (routes, vehicle paths) by arc length: cumulative length, point at s, projection.

Shapes: points ``(N, 2)`` float64 rows [m]; ``cum`` is the ``(N,)`` cumulative arc length [m]
with ``cum[0] = 0``. Zero-length segments are allowed and skipped.

    cum = cumulative_length(pts); s = project(pts, cum, (1.2, 0.4)); x, y = point_at(pts, cum, s + 1.0)
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from cell.geometry import clamp

__all__ = ["cumulative_length", "direction_at", "point_at", "points_at", "project"]

LENGTH_EPS_M = 1e-12  # [m] segments shorter than this have no direction


def cumulative_length(points: np.ndarray | Sequence[Sequence[float]]) -> np.ndarray:
    """``(N,)`` arc length [m] at each vertex of an ``(N, 2)`` polyline."""
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    seg = np.hypot(*np.diff(pts, axis=0).T) if len(pts) > 1 else np.zeros(0)
    return np.concatenate(([0.0], np.cumsum(seg)))


def _segment(cum: np.ndarray, s: float) -> int:
    i = int(np.searchsorted(cum, s, side="right")) - 1
    return min(max(i, 0), max(len(cum) - 2, 0))


def point_at(points: np.ndarray, cum: np.ndarray, s: float) -> tuple[float, float]:
    """The point at arc length ``s`` [m], clamped to the ends."""
    pts = np.asarray(points, dtype=np.float64)
    if len(pts) == 1 or s <= 0.0:
        return float(pts[0, 0]), float(pts[0, 1])
    if s >= cum[-1]:
        return float(pts[-1, 0]), float(pts[-1, 1])
    i = _segment(cum, s)
    length = cum[i + 1] - cum[i]
    u = 0.0 if length <= LENGTH_EPS_M else (s - cum[i]) / length
    p = pts[i] + u * (pts[i + 1] - pts[i])
    return float(p[0]), float(p[1])


def points_at(points: np.ndarray, cum: np.ndarray, s: np.ndarray) -> np.ndarray:
    """``(K, 2)`` points at arc lengths ``s`` (K,): :func:`point_at` for many at once, the same numbers."""
    pts = np.asarray(points, dtype=np.float64)
    s = np.asarray(s, dtype=np.float64)
    if len(pts) == 1:
        return np.broadcast_to(pts[0], (len(s), 2)).copy()
    i = clamp(np.searchsorted(cum, s, side="right") - 1, 0, len(cum) - 2)
    length = cum[i + 1] - cum[i]
    short = length <= LENGTH_EPS_M
    u = np.where(short, 0.0, (s - cum[i]) / np.where(short, 1.0, length))
    p = pts[i] + u[:, None] * (pts[i + 1] - pts[i])
    p = np.where((s >= cum[-1])[:, None], pts[-1], p)
    return np.where((s <= 0.0)[:, None], pts[0], p)  # as point_at: the start wins on a polyline of no length


def direction_at(points: np.ndarray, cum: np.ndarray, s: float) -> tuple[float, float]:
    """Unit direction of travel at arc length ``s`` ((0, 0) on a polyline of no length)."""
    pts = np.asarray(points, dtype=np.float64)
    if len(pts) < 2 or cum[-1] <= LENGTH_EPS_M:
        return 0.0, 0.0
    i = _segment(cum, min(max(s, 0.0), cum[-1]))
    while cum[i + 1] - cum[i] <= LENGTH_EPS_M and i + 2 < len(cum):
        i += 1
    d = pts[i + 1] - pts[i]
    n = math.hypot(d[0], d[1])
    return (0.0, 0.0) if n <= LENGTH_EPS_M else (float(d[0] / n), float(d[1] / n))


def project(points: np.ndarray, cum: np.ndarray, p: Sequence[float], s_min: float = 0.0,
            s_max: float = math.inf) -> float:
    """Arc length [m] of the point of the polyline nearest to ``p``, searched in [s_min, s_max].

    A follower passes its last progress as ``s_min`` (and a window ahead as ``s_max``) so that it
    never jumps back to an earlier pass of the same place.
    """
    pts = np.asarray(points, dtype=np.float64)
    if len(pts) < 2:
        return 0.0
    if len(pts) == 2:  # one segment (a straight route): the same numbers in floats, without the arrays
        (ax, ay), (bx, by) = pts.tolist()
        ex, ey = bx - ax, by - ay
        len_sq = ex * ex + ey * ey
        u = ((float(p[0]) - ax) * ex + (float(p[1]) - ay) * ey) / (len_sq if len_sq > 0.0 else 1.0)
        s = float(cum[0]) + min(max(u, 0.0), 1.0) * math.sqrt(len_sq)
        return min(max(s, max(0.0, s_min)), min(float(cum[-1]), s_max))
    a, b = pts[:-1], pts[1:]
    e = b - a
    len_sq = np.einsum("ij,ij->i", e, e)
    u = np.einsum("ij,ij->i", np.asarray(p, dtype=np.float64) - a, e) / np.where(len_sq > 0.0, len_sq, 1.0)
    s = cum[:-1] + clamp(u, 0.0, 1.0) * np.sqrt(len_sq)
    s = clamp(s, max(0.0, s_min), min(float(cum[-1]), s_max))
    q = points_at(pts, cum, s)
    d = np.hypot(q[:, 0] - p[0], q[:, 1] - p[1])
    return float(s[int(np.argmin(d))])
