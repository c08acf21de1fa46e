"""Speed command from speed sectors (paper Sec. III) plus braking and goal laws.

The steering direction from the fuzzy inference has a membership in each *speed sector*
(triangles over direction centred on the steering sectors, shoulders at the ends). Each
speed sector's speed component is read from its depth through the safety term set (same
terms as safety, one speed fraction per term). The speed is the membership-weighted sum of
the components, times the max speed; it is then capped by

* a braking law on the live forward corridor: ``v <= sqrt(2 a_brake (d_fwd - margin))``;
* a goal law: ``v <= sqrt(2 a_goal (d_goal - stop))`` (never below a small creep speed
  while outside ``stop``), so the robot arrives slowly and does not overshoot;
* ``min(max_speed, speed_cap)``;

and, where the robot steers at its goal itself, by a turning-reach law
(:func:`turn_reach_speed`): no faster than lets it turn onto the goal, so that it does not
circle a goal that lies inside its turning circle for good.

Example:
    mf = speed_sector_mf(np.radians([-90, -60, -30, 0, 30, 60, 90]))
    frac = sector_speed_fraction(steer_rad, mf, components)
"""

from __future__ import annotations

import math

import numpy as np

from robot_agent.fuzzy import trapezoid

__all__ = ["cap_speed", "sector_speed_fraction", "speed_sector_mf", "turn_reach_speed"]


def speed_sector_mf(centres_rad: np.ndarray) -> np.ndarray:
    """``(M, 4)`` trapezoids over the steering direction [rad], one per speed sector.

    Interior sectors are triangles reaching their neighbours' centres; the end sectors keep
    membership 1 beyond their centre out to +-pi.
    """
    c = np.asarray(centres_rad, dtype=np.float64)
    left = np.concatenate([[-math.pi], c[:-1]])
    right = np.concatenate([c[1:], [math.pi]])
    mf = np.column_stack([left, c, c, right])
    mf[0, 0:2] = -math.pi
    mf[-1, 2:4] = math.pi
    return mf


def sector_speed_fraction(steer_rad: float, mf: np.ndarray, components: np.ndarray) -> float:
    """Weighted sum of speed components by the steering direction's speed-sector memberships.

    Args:
        steer_rad: Steering direction [rad] relative to the heading.
        mf: ``(M, 4)`` speed sector trapezoids from :func:`speed_sector_mf`.
        components: ``(M,)`` speed component per sector, fraction of max speed.

    Returns:
        Speed as a fraction of max speed in ``[0, 1]``.
    """
    mu = trapezoid(steer_rad, mf)
    total = float(mu.sum())
    return float(mu @ components) / total if total > 0.0 else 0.0


def cap_speed(
    v_mps: float,
    forward_depth_m: float,
    goal_distance_m: float,
    limit_mps: float,
    brake_decel_mps2: float,
    brake_margin_m: float,
    goal_decel_mps2: float,
    goal_stop_m: float,
    min_goal_speed_mps: float,
) -> float:
    """Apply the braking, goal and hard limits to a speed [m/s]; result in ``[0, limit]``."""
    brake = math.sqrt(2.0 * brake_decel_mps2 * max(forward_depth_m - brake_margin_m, 0.0))
    to_go = goal_distance_m - goal_stop_m
    goal = max(math.sqrt(2.0 * goal_decel_mps2 * to_go), min_goal_speed_mps) if to_go > 0 else 0.0
    return max(0.0, min(v_mps, brake, goal, limit_mps))


def turn_reach_speed(distance_m: float, bearing_rad: float, max_turn_rate_radps: float) -> float:
    """[m/s] The fastest a robot may drive and still turn onto a point ``distance_m`` away at
    ``bearing_rad`` from its heading, at its top turn rate.

    The circle tangent to the heading through the point has radius ``d / (2 sin|bearing|)``; a
    robot driving faster than ``omega R`` turns on a wider circle, round the point (with the
    point abeam at the circle's centre it goes round it for ever). A point behind (|bearing| >=
    90 deg) needs a turn of radius ``d / 2`` at most. Straight ahead there is no limit (inf).
    """
    s = abs(math.sin(bearing_rad)) if abs(bearing_rad) < 0.5 * math.pi else 1.0
    if s <= 0.0:
        return math.inf
    return max_turn_rate_radps * distance_m / (2.0 * s)
