"""Velocity-obstacle baseline of the workcell computer: same inputs, same output, another rule.

A drop-in for :class:`workcell_server.planner.WorkcellPlanner` (``decide`` returns the same
:class:`~workcell_server.views.Decision` records, so the node, the link and the agent are
unchanged). Every report and track is extrapolated to the time the advice takes effect, as in
the paper's planner. Then, per robot:

1. the preferred velocity points at the goal at full speed;
2. each other agent j (moving obstacle or other robot, constant velocity) defines a velocity
   obstacle truncated at ``time_horizon_s``: the robot velocities v for which the relative
   motion brings the centres within ``r_robot + r_j + margin_m`` before the horizon;
3. if the preferred velocity is outside every velocity obstacle, no advice is sent;
4. otherwise the candidates are the controls reachable within one period, on the same
   (speed x turn-rate) grid the paper's search uses; a candidate's velocity is its speed along
   the heading it reaches after one period. The free candidate closest to the preferred
   velocity wins; when none is free, the one with the latest first contact (ties: closest to
   the preferred velocity), flagged ``fallback``;
5. the winner becomes a virtual subgoal and an advised speed exactly like the paper's choice.

Pure numpy; vectors are (..., 2) rows [m] or [m/s]. Not reciprocal (unlike ORCA): the other
vehicles follow their own paths and do not avoid the robot.

    planner = VOPlanner(load_workcell_config(), dt_s=0.1)
    decisions = planner.decide(robot_views, mover_views, t_effect_s=12.3)
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from cell.geometry import arc_pose
from workcell_server.collision_index import collision_index_xy
from workcell_server.config import WorkcellConfig
from workcell_server.predict import Prediction, predict_agents
from workcell_server.search import candidate_controls
from workcell_server.subgoal import virtual_subgoal
from workcell_server.views import Decision, MoverView, RobotView

SPEED_EPS_MPS2 = 1e-12  # [m^2/s^2] |v_rel|^2 below this: no relative motion, never collides
GOAL_EPS_M = 1e-6  # [m] closer than this to the goal: no preferred direction


class VOConfig(BaseModel):
    """Parameters of the velocity-obstacle rule (SI); the grid, lookahead and validity come from
    :class:`WorkcellConfig`, as for the paper's planner. The defaults were picked in closed loop
    (deploy.inprocess) on 30 held-out generated scenarios (random suite indices 1000-1029, not in
    random-200), at 0 ms and at 200 ms / 10 % loss, from horizons {5, 7, 10} s x margins
    {0.1, 0.2, 0.3} m: 5 s / 0.2 m had the most successes at 0 ms and the fewest collisions
    but one at 200 ms (differences of one or two runs in 30)."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    time_horizon_s: float = Field(5.0, gt=0.0)  # [s] velocity obstacles truncated here
    margin_m: float = Field(0.2, ge=0.0)  # [m] added to the summed radii


def time_to_contact(p: np.ndarray, v_rel: np.ndarray, radius: np.ndarray) -> np.ndarray:
    """First time [s] at which |p - v_rel t| = radius for t >= 0.

    Args:
        p: other's position minus own, (..., 2) [m].
        v_rel: own velocity minus other's, (..., 2) [m/s].
        radius: combined radius, broadcast with the leading axes [m].

    Returns:
        Time [s]; 0.0 when already within ``radius``, ``np.inf`` when never.
    """
    return time_to_contact_xy(p[..., 0], p[..., 1], v_rel[..., 0], v_rel[..., 1], radius)


def time_to_contact_xy(px: np.ndarray, py: np.ndarray, vx: np.ndarray, vy: np.ndarray,
                       radius: np.ndarray) -> np.ndarray:
    """:func:`time_to_contact` on the x and y components apart (all broadcast together), for a
    caller that holds them so and need not stack them."""
    pp, pv, vv = px * px + py * py, px * vx + py * vy, vx * vx + vy * vy
    r2 = np.asarray(radius, dtype=np.float64) ** 2
    disc = pv * pv - vv * (pp - r2)
    hits = (pv > 0.0) & (disc >= 0.0) & (vv > SPEED_EPS_MPS2)
    with np.errstate(invalid="ignore", divide="ignore"):
        t = np.where(hits, (pv - np.sqrt(np.maximum(disc, 0.0))) / np.where(hits, vv, 1.0), np.inf)
    return np.where(pp <= r2, 0.0, t)


def in_velocity_obstacle(p: np.ndarray, v_rel: np.ndarray, radius: np.ndarray,
                         horizon_s: float) -> np.ndarray:
    """Whether the relative velocity lies in the velocity obstacle truncated at ``horizon_s``."""
    return time_to_contact(p, v_rel, radius) <= horizon_s


def choose_velocity(cand_v: np.ndarray, v_pref: np.ndarray, p: np.ndarray, v_other: np.ndarray,
                    radius: np.ndarray, horizon_s: float) -> tuple[int, bool, np.ndarray]:
    """Pick the candidate velocity of one robot.

    Args:
        cand_v: (K, 2) candidate velocities [m/s].
        v_pref: (2,) preferred velocity [m/s].
        p: (M, 2) others' positions minus own [m].
        v_other: (M, 2) others' velocities [m/s].
        radius: (M,) combined radii including the margin [m].
        horizon_s: truncation of the velocity obstacles [s].

    Returns:
        (index of the chosen candidate, fallback: no candidate was free, (K,) times to contact).
    """
    ttc = time_to_contact(p[None, :, :], cand_v[:, None, :] - v_other[None, :, :], radius[None, :])
    first = ttc.min(axis=1) if ttc.shape[1] else np.full(len(cand_v), np.inf)  # (K,)
    dist = np.hypot(*(cand_v - v_pref[None, :]).T)
    free = first > horizon_s
    if free.any():
        return int(np.where(free, dist, np.inf).argmin()), False, first
    latest = first.max()
    return int(np.where(first >= latest, dist, np.inf).argmin()), True, first


@dataclass(frozen=True)
class _Advice:
    """The chosen control of one robot and where it leads after one period."""

    v_mps: float  # [m/s]
    omega_radps: float  # [rad/s]
    cost: float  # minus the distance [m/s] of the chosen velocity from the preferred one
    subgoal: tuple[float, float]  # [m]
    fallback: bool  # no candidate was free
    p_next: np.ndarray  # (2,) [m] position after one period
    vel: np.ndarray  # (2,) [m/s] the chosen candidate velocity


class VOPlanner:
    """Velocity-obstacle decision rule with the interface of ``WorkcellPlanner``."""

    def __init__(self, config: WorkcellConfig, dt_s: float, vo: VOConfig | None = None) -> None:
        if not dt_s > 0.0:
            raise ValueError(f"dt_s must be > 0, got {dt_s}")
        self.config = config
        self.vo = vo or VOConfig()
        self.dt_s = float(dt_s)

    def decide(self, robots: Sequence[RobotView], movers: Sequence[MoverView],
               t_effect_s: float) -> list[Decision]:
        """One planning round; one Decision per robot, in input order."""
        if not robots:
            return []
        pred = predict_agents(robots, movers, t_effect_s)
        pos = np.stack([pred.x, pred.y], axis=-1)  # all agents (A, 2) [m]
        vel = np.stack([pred.vx, pred.vy], axis=-1)  # (A, 2) [m/s]
        ages = dict(zip(pred.ids, pred.age_s.tolist(), strict=True))
        return [self._one(pred.n_movers + k, robots[k], pred, pos, vel, ages, t_effect_s)
                for k in range(len(robots))]

    def _one(self, me: int, robot: RobotView, pred: Prediction, pos: np.ndarray, vel: np.ndarray,
             ages: dict[str, float], t_effect_s: float) -> Decision:
        """The decision of the robot in agent row ``me``: no advice while its preferred velocity
        is outside every velocity obstacle, else the advice of :meth:`_advise`."""
        vo = self.vo
        others = [j for j in range(len(pred.ids)) if j != me]
        other_ids = [pred.ids[j] for j in others]
        p = pos[others] - pos[me]
        v_o = vel[others]
        radius = pred.radius_m[others] + pred.radius_m[me] + vo.margin_m
        c_now_arr = collision_index_xy(p[:, 0], p[:, 1], vel[me, 0] - v_o[:, 0], vel[me, 1] - v_o[:, 1])
        c_now = dict(zip(other_ids, c_now_arr.tolist(), strict=True))
        mover_age = {i: ages[i] for i in other_ids}
        to_goal = np.asarray(robot.goal, dtype=np.float64) - pos[me]
        dist = float(np.hypot(*to_goal))
        v_pref = robot.max_speed_mps * to_goal / dist if dist > GOAL_EPS_M else np.zeros(2)
        ttc_pref = time_to_contact(p, v_pref[None, :] - v_o, radius)
        target = other_ids[int(ttc_pref.argmin())] if others and np.isfinite(ttc_pref.min()) else None
        if not others or ttc_pref.min() > vo.time_horizon_s:
            return Decision(robot_id=robot.id, triggered=False, target_id=target, c_now=c_now, c_next={},
                            v_mps=robot.v, omega_radps=robot.omega, cost=0.0, subgoal=None,
                            advised_speed_mps=None, valid_until_s=None, fallback=False,
                            data_age_s=ages[robot.id], mover_age_s=mover_age)
        nxt = self._advise(robot, pos[me], float(pred.theta[me]), v_pref, p, v_o, radius, to_goal)
        p_next = pos[others] + v_o * self.dt_s - nxt.p_next
        c_next_arr = collision_index_xy(p_next[:, 0], p_next[:, 1], nxt.vel[0] - v_o[:, 0],
                                        nxt.vel[1] - v_o[:, 1])
        return Decision(robot_id=robot.id, triggered=True, target_id=target, c_now=c_now,
                        c_next=dict(zip(other_ids, c_next_arr.tolist(), strict=True)),
                        v_mps=nxt.v_mps, omega_radps=nxt.omega_radps, cost=nxt.cost, subgoal=nxt.subgoal,
                        advised_speed_mps=nxt.v_mps, valid_until_s=t_effect_s + self.config.valid_for_s,
                        fallback=nxt.fallback, data_age_s=ages[robot.id], mover_age_s=mover_age)

    def _advise(self, robot: RobotView, pos: np.ndarray, theta: float, v_pref: np.ndarray, p: np.ndarray,
                v_o: np.ndarray, radius: np.ndarray, to_goal: np.ndarray) -> _Advice:
        """The grid control of one robot (at ``pos`` [m], heading ``theta`` [rad]) closest to
        ``v_pref`` outside the velocity obstacles of the others (``p``, ``v_o``, ``radius``)."""
        cfg = self.config
        amax = np.nan if robot.max_accel_mps2 is None else robot.max_accel_mps2
        v_c, w_c = candidate_controls(np.array([robot.v]), np.array([robot.max_speed_mps]), np.array([amax]),
                                      np.array([robot.max_turn_rate_radps]), self.dt_s,
                                      cfg.speed_grid_size, cfg.turn_grid_size)
        v_c, w_c = v_c[0], w_c[0]
        th_c = theta + w_c * self.dt_s
        cand = np.stack([v_c * np.cos(th_c), v_c * np.sin(th_c)], axis=-1)
        best, fallback, _ = choose_velocity(cand, v_pref, p, v_o, radius, self.vo.time_horizon_s)
        v, w = float(v_c[best]), float(w_c[best])
        nx, ny, nth = arc_pose(pos[0], pos[1], theta, v, w, self.dt_s)
        sub = virtual_subgoal(pos[None, :], np.array([[float(nx), float(ny)]]), np.array([float(nth)]),
                              to_goal[None, :] + pos[None, :], cfg.subgoal_lookahead_m,
                              along_heading=cfg.subgoal_direction == "heading")[0]
        return _Advice(v_mps=v, omega_radps=w, cost=-float(np.hypot(*(cand[best] - v_pref))),
                       subgoal=(float(sub[0]), float(sub[1])), fallback=fallback,
                       p_next=np.array([float(nx), float(ny)]), vel=cand[best])
