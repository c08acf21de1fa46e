"""The baseline planner: turn toward the target (goal or held subgoal) at full speed.

It ignores the sonar entirely, so it is the reference a real planner must beat.

    planner = DirectPlanner()
    out = planner.step(ranges, (0.0, 0.0, 0.0), (1.0, 1.0), 0.3, 1.745)
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from cell.geometry import wrap_angle

HEADING_GAIN = 2.0  # [1/s] turn rate per radian of heading error


@dataclass(frozen=True)
class DirectOutput:
    v_mps: float
    omega_radps: float
    pattern: int | None = None


class DirectPlanner:
    """Proportional heading control toward the target, always at the allowed speed."""

    name = "direct"

    def step(
        self,
        ranges: np.ndarray,
        pose: tuple[float, float, float],
        target: tuple[float, float],
        max_speed_mps: float,
        max_turn_rate_radps: float,
        speed_cap_mps: float | None = None,
        goal_distance_m: float | None = None,
    ) -> DirectOutput:
        x, y, theta = pose
        err = wrap_angle(math.atan2(target[1] - y, target[0] - x) - theta)
        omega = max(-max_turn_rate_radps, min(max_turn_rate_radps, HEADING_GAIN * err))
        v = max_speed_mps if speed_cap_mps is None else min(max_speed_mps, speed_cap_mps)
        return DirectOutput(v_mps=v, omega_radps=omega)
