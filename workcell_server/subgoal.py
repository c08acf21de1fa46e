"""Virtual subgoal from the robot's current and next positions and its target (Sec. III).

subgoal = p_next + L * u, with L the lookahead clipped to the distance from p_next to the goal
and u the unit direction given by ``heading_next_rad`` when ``along_heading`` (default), else
the chord unit(p_next - p_now). The planner passes theta + omega * tau (``subgoal_turn_lead_s``;
tau = one period gives the arc tangent at p_next): a robot that turns toward its subgoal at
jog = k x bearing turns at about k tau omega, so omega dt (k tau = 0.3 for the fuzzy planner's
k = 3/s) carries only a third of the chosen turn rate. The chord carries half of omega dt. When
the robot barely moves the chord falls back to the heading direction. Arrays are (N, 2) rows [m].

    sg = virtual_subgoal(np.array([[0.0, 0.0]]), np.array([[0.0, 0.03]]), np.array([np.pi / 2]),
                         np.array([[0.0, 7.0]]), lookahead_m=1.0)  # -> [[0.0, 1.03]]
"""

from __future__ import annotations

import numpy as np

MIN_STEP_M = 1e-6  # [m] displacement below this uses the next heading instead of the chord


def virtual_subgoal(
    p_now: np.ndarray,
    p_next: np.ndarray,
    heading_next_rad: np.ndarray,
    goal: np.ndarray,
    lookahead_m: float,
    along_heading: bool = True,
) -> np.ndarray:
    """Virtual subgoal positions.

    Args:
        p_now: current positions, (N, 2) [m].
        p_next: positions after one control period under the chosen control, (N, 2) [m].
        heading_next_rad: subgoal directions, (N,) [rad] (chord mode: used when nearly stopped).
        goal: goal positions, (N, 2) [m].
        lookahead_m: distance placed beyond p_next [m].
        along_heading: direction = heading_next_rad (True) or the chord p_now -> p_next.

    Returns:
        (N, 2) subgoal positions [m].
    """
    step = p_next - p_now
    step_len = np.hypot(step[..., 0], step[..., 1])
    heading_dir = np.stack([np.cos(heading_next_rad), np.sin(heading_next_rad)], axis=-1)
    moving = (step_len > MIN_STEP_M) & (not along_heading)
    unit = np.where(
        moving[..., None], step / np.where(moving, step_len, 1.0)[..., None], heading_dir
    )
    to_goal = goal - p_next
    reach_m = np.minimum(lookahead_m, np.hypot(to_goal[..., 0], to_goal[..., 1]))
    return p_next + reach_m[..., None] * unit
