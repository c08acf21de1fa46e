"""Unicycle and constant-velocity motion used for latency compensation and the search.

Poses are split arrays x, y, theta ([m], [m], [rad], CCW from +x) that broadcast together;
``arc_pose`` integrates a constant (v, omega) exactly (a circular arc, a line when omega ~ 0).

    x1, y1, th1 = arc_pose(0.0, 0.0, 0.0, v=1.0, omega=np.pi / 2, t_s=1.0)
    # quarter circle of radius 2/pi: x1 = y1 = 0.6366 m, th1 = pi/2 rad
"""

from __future__ import annotations

import numpy as np

STRAIGHT_EPS_RADPS = 1e-9  # [rad/s] |omega| below this integrates as a straight line


def arc_pose(
    x: np.ndarray | float,
    y: np.ndarray | float,
    theta: np.ndarray | float,
    v: np.ndarray | float,
    omega: np.ndarray | float,
    t_s: np.ndarray | float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Pose after holding forward speed v [m/s] and turn rate omega [rad/s] for t_s [s].

    All arguments broadcast; t_s may be negative (back-extrapolation).

    Returns:
        (x, y, theta) after t_s, theta unwrapped (theta + omega * t_s).
    """
    omega = np.asarray(omega, dtype=np.float64)
    dth = omega * t_s
    theta1 = theta + dth
    straight = np.abs(omega) < STRAIGHT_EPS_RADPS
    safe_w = np.where(straight, 1.0, omega)
    # chord length / heading of the chord; for straight motion the chord is v*t along theta
    dx_arc = v / safe_w * (np.sin(theta1) - np.sin(theta))
    dy_arc = -v / safe_w * (np.cos(theta1) - np.cos(theta))
    dx = np.where(straight, v * t_s * np.cos(theta), dx_arc)
    dy = np.where(straight, v * t_s * np.sin(theta), dy_arc)
    return x + dx, y + dy, theta1


def wrap_angle(a: np.ndarray | float) -> np.ndarray | float:
    """Wrap an angle [rad] to [-pi, pi)."""
    return (np.asarray(a) + np.pi) % (2.0 * np.pi) - np.pi
