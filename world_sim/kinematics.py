"""Command limits of the simulated robot (the integrator is ``cell.geometry.unicycle_step``).

Example:
    v, omega = clip_command(0.5, 3.0, 0.0, robot_spec, 0.1)
"""

from __future__ import annotations

import math

from cell.scenario import RobotSpec

__all__ = ["clip_command"]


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
