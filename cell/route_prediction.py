"""Where a vehicle on a known route will be: localize an observed track, follow the route.

The route is the obstacle's traversal polyline (:func:`cell.motion.traversal`): ``loop`` closes
back to the first waypoint, ``patrol`` goes to the last waypoint and back, ``once`` stops at the
end. An observed track ``(x, y)`` [m] with velocity ``(vx, vy)`` [m/s] is placed at the arc
length of the nearest route point among the segments whose direction agrees with the velocity
(the way out and the way back of a patrol pass the same points; the velocity says which pass).
A stopped track (speed below :data:`STOPPED_SPEED_MPS`) is placed at the nearest point of the
whole route, last pass first, so a ``once`` vehicle standing at its end is at the end. From there
the vehicle is assumed to move on at the spec's speed, as :func:`cell.motion.obstacle_state` moves
it, so a track observed at its true state predicts the true future state. Whether the route is
known to the caller (``route_known``) is the caller's decision.

Example:
    s_m = localize(spec, (2.1, 0.4), (0.5, 0.0))  # [m] arc length on the traversal
    x, y, vx, vy = predict(spec, (2.1, 0.4), (0.5, 0.0), np.arange(1, 31) * 0.1)  # (30,) each
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from cell.geometry import clamp
from cell.motion import traversal
from cell.scenario import ObstacleSpec

__all__ = ["STOPPED_SPEED_MPS", "localize", "predict"]

STOPPED_SPEED_MPS = 1e-6  # [m/s] an observed speed below this carries no direction
LENGTH_EPS_M = 1e-12  # [m] segments shorter than this are skipped


def _route(spec: ObstacleSpec) -> tuple[np.ndarray, np.ndarray, float]:
    if spec.waypoints is None:
        raise ValueError(f"obstacle {spec.id!r}: no waypoint route to predict along")
    return traversal(spec)


def localize(spec: ObstacleSpec, track_xy: Sequence[float], track_v: Sequence[float]) -> float:
    """Arc length [m] on the traversal polyline where an observed vehicle is.

    Args:
        spec: Obstacle with ``waypoints``.
        track_xy: Observed position ``(x, y)`` [m]; it may be off the route.
        track_v: Observed velocity ``(vx, vy)`` [m/s].

    Returns:
        ``s`` in ``[0, cycle length]`` [m]: the nearest route point among segments whose
        direction agrees with the velocity (all segments if the track is stopped or none agree).

    Raises:
        ValueError: ``spec`` has no waypoints.
    """
    g = _segments(spec)
    px, py = float(track_xy[0]), float(track_xy[1])
    vx, vy = float(track_v[0]), float(track_v[1])
    u = clamp(((px - g.ax) * g.ex + (py - g.ay) * g.ey) / g.denom, 0.0, 1.0)
    dist_m = np.hypot(g.ax + u * g.ex - px, g.ay + u * g.ey - py)
    usable = g.usable
    if math.hypot(vx, vy) >= STOPPED_SPEED_MPS:
        agrees = usable & (g.ex * vx + g.ey * vy > 0.0)
        usable = agrees if agrees.any() else usable
    if not usable.any():  # a route of no length
        return 0.0
    dist_m = np.where(usable, dist_m, np.inf)
    i = len(dist_m) - 1 - int(np.argmin(dist_m[::-1]))  # ties: the later pass
    return float(g.cum[i] + u[i] * g.seg_m[i])


@dataclass(frozen=True)
class _Segments:
    """A traversal's segments as columns (S,): start, direction vector, length, the divisor of
    the projection (length squared, 1 where it is too short to use) and which are usable."""

    ax: np.ndarray
    ay: np.ndarray
    ex: np.ndarray
    ey: np.ndarray
    seg_m: np.ndarray
    denom: np.ndarray
    usable: np.ndarray
    cum: np.ndarray


@lru_cache(maxsize=256)
def _segments(spec: ObstacleSpec) -> _Segments:
    pts, cum, _ = _route(spec)
    e = np.diff(pts, axis=0)
    seg_m = np.diff(cum)
    usable = seg_m > LENGTH_EPS_M
    return _Segments(pts[:-1, 0].copy(), pts[:-1, 1].copy(), e[:, 0].copy(), e[:, 1].copy(), seg_m,
                     np.where(usable, seg_m**2, 1.0), usable, cum)


def _state_at(spec: ObstacleSpec, s_m: np.ndarray) -> tuple[np.ndarray, ...]:
    """``(x, y, vx, vy)`` arrays at cycle arc lengths ``s_m`` (the formulas of obstacle_state)."""
    pts, cum, total = _route(spec)
    if total <= 0.0:
        zero = np.zeros_like(s_m)
        return zero + pts[0, 0], zero + pts[0, 1], zero, zero.copy()
    g = _segments(spec)
    ended = None
    if spec.repeat == "once":
        ended = s_m >= total
        s_m = np.minimum(s_m, total)
    else:
        s_m = np.fmod(s_m, total)
    i = clamp(np.searchsorted(cum, s_m, side="right") - 1, 0, len(cum) - 2)
    length = g.seg_m[i]
    stopped = length <= 0.0 if ended is None else ended | (length <= 0.0)
    safe = np.where(stopped, 1.0, length)
    frac = np.where(stopped, 0.0, (s_m - cum[i]) / safe)
    ex, ey = g.ex[i], g.ey[i]
    x, y = g.ax[i] + frac * ex, g.ay[i] + frac * ey
    if ended is not None and ended.any():
        x, y = np.where(ended, pts[-1, 0], x), np.where(ended, pts[-1, 1], y)
    vx = np.where(stopped, 0.0, spec.speed_mps * ex / safe)
    vy = np.where(stopped, 0.0, spec.speed_mps * ey / safe)
    return x, y, vx, vy


def predict(spec: ObstacleSpec, track_xy: Sequence[float], track_v: Sequence[float],
            dt_s: float | np.ndarray) -> tuple:
    """Predicted state of a vehicle on its known route ``dt_s`` after an observation.

    The vehicle is localized (:func:`localize`) and moved on along the traversal at
    ``spec.speed_mps``: it turns at corners, reverses at a patrol's ends, wraps round a loop and
    stops (velocity 0) at the end of a ``once`` route. A constant-velocity obstacle (no
    waypoints) moves on from the track along its known heading at its known speed.

    Args:
        spec: Obstacle with ``waypoints``, or start + heading (a straight path).
        track_xy: Observed position ``(x, y)`` [m].
        track_v: Observed velocity ``(vx, vy)`` [m/s].
        dt_s: Look-ahead [s] >= 0, a scalar or an array (any shape).

    Returns:
        ``(x, y, vx, vy)`` [m, m, m/s, m/s]: floats for a scalar ``dt_s``, else arrays of its shape.
    """
    dt = np.asarray(dt_s, dtype=np.float64)
    if spec.waypoints is None:  # a known straight path: on from the track along the heading
        assert spec.heading_rad is not None
        ahead = spec.speed_mps * np.maximum(dt, 0.0)
        c, s = math.cos(spec.heading_rad), math.sin(spec.heading_rad)
        out = (track_xy[0] + c * ahead, track_xy[1] + s * ahead, np.full(dt.shape, spec.speed_mps * c),
               np.full(dt.shape, spec.speed_mps * s))
        return tuple(float(v) for v in out) if dt.ndim == 0 else out
    s0_m = localize(spec, track_xy, track_v)
    s_m = s0_m + spec.speed_mps * np.maximum(dt.ravel(), 0.0)
    out = tuple(c.reshape(dt.shape) for c in _state_at(spec, s_m))
    return tuple(float(c) for c in out) if dt.ndim == 0 else out
