"""Following a time-stamped plan from the workcell by the robot's own clock.

A plan (``protocol.messages.Subgoal`` with ``plan_xy``) says where the robot should be at each
sim time ``t0 + k dt`` and how fast it should go there. Every tick the agent looks up the plan at
its own time ``t``: it steers at the plan's point ``lookahead_s`` later (at least
``min_lookahead_m`` away, further along the plan), and its speed cap is the plan's speed at
``t`` corrected by how far the robot is ahead of or behind the plan's point for ``t`` (a robot
that is behind speeds up to catch up, one that is ahead slows down), never above the top speed.
A packet that is late changes nothing: its plan is looked up at the robot's time, not at the
time it arrived. A robot that faces away from the point it steers at turns towards it first
(``turn_first``): a plan that goes back the way the robot came (an escape into a bay behind it) is
not driven as a wide loop at speed through what the plan keeps clear of. Where the robot is on
the plan is looked for within ``window_m`` of where the plan wants it now and within
``window_s`` of the plan's time, so a plan that pulls aside and comes back past its own start,
or waits and comes back out beside its way in, is driven out before it is driven back. Pure
numpy, no bus.

    target, cap = follow_plan(plan_t0, plan_dt, xy, v, t=12.3, x=3.0, y=1.0, max_speed_mps=0.5)
    factor, turn = turn_first(target, x=3.0, y=1.0, theta=1.57)  # cap * factor; turn in place by turn

The workcell asks ``track_plan`` where a robot following a plan this way would really be (a
unicycle turning at its turn rate, not the plan's points): the positions it checks a plan it
is unsure of against (``workcell_server.spacetime``).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from cell.geometry import wrap_angle
from cell.polyline import cumulative_length, point_at, project

LOOKAHEAD_S = 0.8  # [s] the point steered at is this much later along the plan
MIN_LOOKAHEAD_M = 0.4  # [m] ... and at least this far away along it
CATCH_UP_PER_S = 0.8  # [1/s] speed correction per metre ahead of / behind the plan's point
# [m] the robot is placed on the plan within this much of where the plan wants it now: a plan that
# pulls aside and comes back past its own start (wait for a cart to pass, then go on) must not
# place a robot still on its way out on its way back (fms 282: it steered down the way back into
# the cart's lane and stopped there, the plan's speed being for a point 1.5 m behind it)
WINDOW_M = 1.0
# [s] ... and within the part of the plan from this long before the robot's time to this long after:
# a plan that pulls aside to a wall, waits there and comes back out along a line 0.2 m from its way
# in has both within 1 m (fms 134, link seed 134: the robot, short of the wall, was placed on the way
# back out, ahead of the plan, and stopped where a cart passing clipped it)
WINDOW_S = 1.0
TURN_FIRST_RAD = math.radians(90.0)  # [rad] heading error to the point steered at beyond which it turns in place
# [1/s] turn rate per radian of heading error to the point steered at, in ``track_plan`` (the
# agent's subgoal tracking gain, robot_agent/data/planner.yaml; its sonar avoidance left out)
TRACK_TURN_GAIN_PER_S = 3.0


def follow_plan(t0_s: float, dt_s: float, xy: Sequence[Sequence[float]], v: Sequence[float], t: float, x: float,
                y: float, max_speed_mps: float, lookahead_s: float = LOOKAHEAD_S,
                min_lookahead_m: float = MIN_LOOKAHEAD_M, catch_up_per_s: float = CATCH_UP_PER_S,
                window_m: float = WINDOW_M, window_s: float = WINDOW_S) -> tuple[tuple[float, float], float]:
    """The point to steer at [m] and the speed cap [m/s] at sim time ``t`` from position (x, y).

    Args:
        t0_s, dt_s: sim time of the plan's first point and the time between points [s].
        xy: ``(N, 2)`` plan points [m]; ``v``: ``(N,)`` plan speeds [m/s].
        t: the robot's sim time [s]; before ``t0_s`` the plan's start holds, after its end its end.
        x, y: the robot's position [m].
        max_speed_mps: the robot's top speed (the cap never exceeds it).
    """
    return _follow(_plan_arrays(t0_s, dt_s, xy, v), t, x, y, max_speed_mps, lookahead_s, min_lookahead_m,
                   catch_up_per_s, window_m, window_s)


def _plan_arrays(t0_s: float, dt_s: float, xy: Sequence[Sequence[float]], v: Sequence[float]
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """A plan as ``_follow`` reads it: points (N, 2), speeds, arc lengths and times (N,)."""
    pts = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
    return pts, np.asarray(v, dtype=np.float64), cumulative_length(pts), t0_s + dt_s * np.arange(len(pts))


def _follow(plan: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray], t: float, x: float, y: float,
            max_speed_mps: float, lookahead_s: float = LOOKAHEAD_S, min_lookahead_m: float = MIN_LOOKAHEAD_M,
            catch_up_per_s: float = CATCH_UP_PER_S, window_m: float = WINDOW_M,
            window_s: float = WINDOW_S) -> tuple[tuple[float, float], float]:
    """``follow_plan`` on a plan's ``_plan_arrays`` (built once for a plan looked up many times)."""
    pts, speeds, cum, times = plan
    s_plan = float(np.interp(t, times, cum))  # [m] where the plan wants the robot now
    s_ahead = float(np.interp(t + lookahead_s, times, cum))
    lo = max(s_plan - window_m, float(np.interp(t - window_s, times, cum)))
    hi = min(s_plan + window_m, float(np.interp(t + window_s, times, cum)))
    s_me = project(pts, cum, (x, y), lo, hi)
    total = float(cum[-1])
    s_target = min(max(s_ahead, s_me + min_lookahead_m), total)
    target = point_at(pts, cum, s_target) if total > 0.0 else (float(pts[-1, 0]), float(pts[-1, 1]))
    v_plan = float(np.interp(t, times, speeds))
    cap = v_plan + catch_up_per_s * (s_plan - s_me)
    if s_plan >= total - 1e-9 and v_plan <= 1e-9:
        cap = min(cap, catch_up_per_s * math.hypot(pts[-1, 0] - x, pts[-1, 1] - y))  # it ends waiting there
    return (float(target[0]), float(target[1])), float(min(max(cap, 0.0), max_speed_mps))


def turn_first(target: Sequence[float], x: float, y: float, theta: float,
               turn_first_rad: float = TURN_FIRST_RAD) -> tuple[float, float | None]:
    """How a robot at (x, y) heading ``theta`` [rad] gets onto the point it steers at: the factor
    on its speed cap (1 within ``turn_first_rad`` / 2 of heading error, down to 0 at
    ``turn_first_rad``) and, beyond ``turn_first_rad`` / 2, the heading error [rad] to turn by at
    once (the planner's own turn would wander with the sonar; a round robot turning in place
    touches nothing it did not already touch), else None."""
    err = wrap_angle(math.atan2(target[1] - y, target[0] - x) - theta)
    factor = min(1.0, max(0.0, 2.0 - 2.0 * abs(err) / turn_first_rad))
    return factor, (err if abs(err) > 0.5 * turn_first_rad else None)


def track_plan(t0_s: float, dt_s: float, xy: Sequence[Sequence[float]], v: Sequence[float], x: float, y: float,
               theta: float, speed_mps: float, max_speed_mps: float, max_turn_rate_radps: float,
               max_accel_mps2: float, tick_s: float, ticks: int, every: int = 1,
               turn_gain_per_s: float = TRACK_TURN_GAIN_PER_S) -> np.ndarray:
    """Where a unicycle following the plan from sim time ``t0_s`` by ``follow_plan`` and
    ``turn_first`` is: ``(ticks // every, 2)`` positions [m] after every ``every`` of ``ticks``
    ticks of ``tick_s`` [s]. Each tick it steers at ``follow_plan``'s point at
    ``turn_gain_per_s`` per radian of heading error (up to ``max_turn_rate_radps``), its speed
    goes towards the cap times ``turn_first``'s factor at up to ``max_accel_mps2`` (inf: at
    once), and it moves on its new heading.

    Args:
        t0_s, dt_s, xy, v: the plan, as for ``follow_plan``.
        x, y, theta, speed_mps: the robot's pose [m, m, rad] and speed [m/s] at ``t0_s``.
    """
    out = np.empty((ticks // every, 2))
    plan = _plan_arrays(t0_s, dt_s, xy, v)
    for k in range(1, ticks + 1):
        t = t0_s + (k - 1) * tick_s
        target, cap = _follow(plan, t, x, y, max_speed_mps)
        factor, _ = turn_first(target, x, y, theta)
        err = wrap_angle(math.atan2(target[1] - y, target[0] - x) - theta)
        omega = max(-max_turn_rate_radps, min(max_turn_rate_radps, turn_gain_per_s * err))
        dv = max_accel_mps2 * tick_s
        speed_mps = speed_mps + max(-dv, min(dv, cap * factor - speed_mps))
        theta = theta + omega * tick_s
        x, y = x + speed_mps * math.cos(theta) * tick_s, y + speed_mps * math.sin(theta) * tick_s
        if k % every == 0:
            out[k // every - 1] = (x, y)
    return out
