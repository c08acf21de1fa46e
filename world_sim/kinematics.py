"""Unicycle kinematics: exact arc integration and command limits.

Pose is ``(3,)`` float64 ``[x, y, theta]`` [m, m, rad], theta CCW from +x, wrapped to
(-pi, pi]. Commands are forward speed ``v`` [m/s] and turn rate ``omega`` [rad/s].

Example:
    v, omega = clip_command(0.5, 3.0, 0.0, robot_spec, 0.1)
    pose = unicycle_step(np.array([0.0, 0.0, 0.0]), v, omega, 0.1)
"""

from __future__ import annotations

import math

import numpy as np

from world_sim.scenario import RobotSpec

__all__ = ["OMEGA_STRAIGHT_EPS_RADPS", "clip_command", "unicycle_step", "wrap_angle"]

OMEGA_STRAIGHT_EPS_RADPS = 1e-9  # [rad/s] below this |omega| the step is a straight line


def wrap_angle(theta_rad: float) -> float:
    """Wrap an angle to (-pi, pi] [rad]."""
    w = math.remainder(theta_rad, 2.0 * math.pi)  # [-pi, pi]
    return math.pi if w == -math.pi else w


def unicycle_step(pose: np.ndarray, v_mps: float, omega_radps: float, dt_s: float) -> np.ndarray:
    """Integrate constant ``(v, omega)`` over ``dt_s`` exactly (circular arc).

    Args:
        pose: ``(3,)`` ``[x, y, theta]`` [m, m, rad].
        v_mps: Forward speed [m/s].
        omega_radps: Turn rate [rad/s], CCW positive.
        dt_s: Step length [s].

    Returns:
        New ``(3,)`` pose, theta wrapped to (-pi, pi].
    """
    x, y, th = float(pose[0]), float(pose[1]), float(pose[2])
    if abs(omega_radps) < OMEGA_STRAIGHT_EPS_RADPS:
        x += v_mps * dt_s * math.cos(th)
        y += v_mps * dt_s * math.sin(th)
        th_new = th + omega_radps * dt_s
    else:
        th_new = th + omega_radps * dt_s
        r = v_mps / omega_radps  # [m] signed turning radius
        x += r * (math.sin(th_new) - math.sin(th))
        y -= r * (math.cos(th_new) - math.cos(th))
    return np.array([x, y, wrap_angle(th_new)])


def clip_command(
    v_cmd: float, omega_cmd: float, v_prev: float, spec: RobotSpec, dt_s: float
) -> tuple[float, float]:
    """Limit a command to what the robot can do this tick.

    ``v`` in ``[0, max_speed]`` (no reversing), ``|omega| <= max_turn_rate`` and, when
    ``max_accel`` is set, ``|v - v_prev| <= max_accel * dt``. A NaN or infinite component
    makes the whole command ``(0, 0)``.

    Args:
        v_cmd: Requested speed [m/s].
        omega_cmd: Requested turn rate [rad/s].
        v_prev: Speed applied last tick [m/s].
        spec: Robot limits.
        dt_s: Tick length [s].

    Returns:
        ``(v, omega)`` [m/s, rad/s].
    """
    if not (math.isfinite(v_cmd) and math.isfinite(omega_cmd)):
        return 0.0, 0.0
    v = min(max(float(v_cmd), 0.0), spec.max_speed_mps)
    if spec.max_accel_mps2 is not None:
        dv = spec.max_accel_mps2 * dt_s  # [m/s] per tick
        v = min(max(v, v_prev - dv), v_prev + dv)
        v = min(max(v, 0.0), spec.max_speed_mps)
    w_max = spec.max_turn_rate_radps
    omega = min(max(float(omega_cmd), -w_max), w_max)
    return v, omega
