"""Geometry helpers of the cell, one copy each: angles, the sonar ring, exact unicycle arcs,
distances to wall segments.

Conventions: SI (m, s, rad), REP 103 frames (x forward, angles CCW from +x). Points are
``(N, 2)`` float64 rows, wall segments ``(K, 4)`` rows ``[x1, y1, x2, y2]``.

Example:
    x1, y1, th1 = arc_pose(0.0, 0.0, 0.0, v=1.0, omega=np.pi / 2, t_s=1.0)  # quarter circle
    pose = unicycle_step(np.array([0.0, 0.0, 0.0]), 0.3, 0.5, 0.1)         # wrapped theta
"""

from __future__ import annotations

import math

import numpy as np

__all__ = [
    "STRAIGHT_EPS_RADPS",
    "arc_pose",
    "clamp",
    "point_segment_distances",
    "segments_points_distances",
    "sensor_angles",
    "time_from_rest_s",
    "unicycle_step",
    "wrap_angle",
]

STRAIGHT_EPS_RADPS = 1e-9  # [rad/s] below this |omega| a step integrates as a straight line


def clamp(x, lo, hi):
    """``np.clip(x, lo, hi)``'s numbers (``minimum(maximum(x, lo), hi)``) without its Python-level
    dispatch, a few microseconds a call that the planners' thousands of calls a tick add up."""
    return np.minimum(np.maximum(x, lo), hi)


def wrap_angle(theta_rad: float) -> float:
    """Wrap an angle to (-pi, pi] [rad] (exact: IEEE remainder, no rounding)."""
    w = math.remainder(theta_rad, 2.0 * math.pi)  # [-pi, pi]
    return math.pi if w == -math.pi else w


def sensor_angles(count: int) -> np.ndarray:
    """Mounting angles of ``count`` sensors evenly spaced CCW around the rim.

    Args:
        count: Number of sensors, >= 1.

    Returns:
        ``(S,)`` angles [rad] relative to the robot heading; sensor 0 is 0 (forward).
    """
    if count < 1:
        raise ValueError(f"sensor count must be >= 1, got {count}")
    return np.arange(count, dtype=np.float64) * (2.0 * math.pi / count)


def arc_pose(
    x: np.ndarray | float,
    y: np.ndarray | float,
    theta: np.ndarray | float,
    v: np.ndarray | float,
    omega: np.ndarray | float,
    t_s: np.ndarray | float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Pose after holding forward speed v [m/s] and turn rate omega [rad/s] for t_s [s].

    The exact integral of the unicycle: a circular arc, a straight line when
    ``|omega| < STRAIGHT_EPS_RADPS``. All arguments broadcast; t_s may be negative
    (back-extrapolation).

    Returns:
        (x, y, theta) after t_s, theta unwrapped (theta + omega * t_s).
    """
    omega = np.asarray(omega, dtype=np.float64)
    theta1 = theta + omega * t_s
    straight = np.abs(omega) < STRAIGHT_EPS_RADPS
    safe_w = np.where(straight, 1.0, omega)
    dx_arc = v / safe_w * (np.sin(theta1) - np.sin(theta))
    dy_arc = -v / safe_w * (np.cos(theta1) - np.cos(theta))
    dx = np.where(straight, v * t_s * np.cos(theta), dx_arc)
    dy = np.where(straight, v * t_s * np.sin(theta), dy_arc)
    return x + dx, y + dy, theta1


def unicycle_step(pose: np.ndarray, v_mps: float, omega_radps: float, dt_s: float) -> np.ndarray:
    """One step of :func:`arc_pose` for a ``(3,)`` pose ``[x, y, theta]``; theta wrapped."""
    x, y, th = arc_pose(float(pose[0]), float(pose[1]), float(pose[2]), v_mps, omega_radps, dt_s)
    return np.array([float(x), float(y), wrap_angle(float(th))])


def time_from_rest_s(dist_m: float, v_max_mps: float, accel_mps2: float) -> float:
    """[s] to cover ``dist_m`` from rest, accelerating at ``accel_mps2`` up to ``v_max_mps``."""
    d_acc = v_max_mps * v_max_mps / (2 * accel_mps2)
    if dist_m <= d_acc:
        return math.sqrt(2 * dist_m / accel_mps2)
    return v_max_mps / accel_mps2 + (dist_m - d_acc) / v_max_mps


def point_segment_distances(point: np.ndarray, segments: np.ndarray) -> np.ndarray:
    """Distances [m] from one ``(2,)`` point to each of ``(K, 4)`` segments -> ``(K,)``."""
    a = segments[:, :2]
    e = segments[:, 2:] - a
    w = point - a
    len_sq = np.einsum("ij,ij->i", e, e)
    u = np.einsum("ij,ij->i", w, e) / np.where(len_sq > 0.0, len_sq, 1.0)
    np.clip(u, 0.0, 1.0, out=u)
    d = w - u[:, None] * e
    return np.sqrt(np.einsum("ij,ij->i", d, d))


def segments_points_distances(segments: np.ndarray, px: np.ndarray, py: np.ndarray) -> np.ndarray:
    """Distances [m] from each of ``(K, 4)`` segments to each of P points ``px, py`` ``(P,)`` ->
    ``(K, P)``: :func:`point_segment_distances` for many points at once (a planner's candidates),
    laid out segments first, so that the nearest segment is a reduction over whole rows."""
    ax, ay = segments[:, 0:1], segments[:, 1:2]  # (K, 1)
    ex, ey = segments[:, 2:3] - ax, segments[:, 3:4] - ay
    len_sq = ex * ex + ey * ey
    wx, wy = px[None, :] - ax, py[None, :] - ay
    u = clamp((wx * ex + wy * ey) / np.where(len_sq > 0.0, len_sq, 1.0), 0.0, 1.0)
    return np.hypot(wx - u * ex, wy - u * ey)
